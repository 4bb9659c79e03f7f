"""deploy/compose.yaml, read as YAML (no Docker engine here to run it): two replicas built
from the Dockerfile, nginx in front with the shipped config, each waiting on health."""

from __future__ import annotations

import re

import pytest
import yaml

from tests.conftest import REPO

DEPLOY = REPO / "deploy"
REPLICAS = ("replica-1", "replica-2")


def interpolated(text: str) -> str:
    """Compose's ``${NAME:-default}`` as its default, ``${NAME:?message}`` as a value."""
    text = re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", text)
    return re.sub(r"\$\{[A-Z_]+:\?[^}]*\}", "set", text)


@pytest.fixture(scope="module")
def compose() -> dict:
    return yaml.safe_load(interpolated((DEPLOY / "compose.yaml").read_text()))


@pytest.fixture(scope="module")
def services(compose) -> dict:
    return compose["services"]


def test_top_level_has_only_compose_keys(compose):
    assert set(compose) - {"name", "services"} == {"x-replica"}
    assert set(compose["services"]) == {*REPLICAS, "nginx"}


@pytest.mark.parametrize("name", REPLICAS)
def test_replica_is_the_dockerfile_image_waiting_on_readyz(services, name):
    replica = services[name]
    assert (DEPLOY / replica["build"]["context"] / "Dockerfile").resolve() == REPO / "Dockerfile"
    assert replica["image"] == services[REPLICAS[0]]["image"]
    assert "ports" not in replica, "replicas are reached through nginx only"
    assert replica["expose"] == ["8000"]
    assert replica["environment"]["COSTRASTERKIT_TOKEN"] == "set"
    source, target, mode = replica["volumes"][0].split(":")
    assert (DEPLOY / source).resolve() == REPO / "rasters" and mode == "ro"
    assert target == replica["environment"]["COSTRASTERKIT_RASTERS"]
    check = replica["healthcheck"]
    assert check["test"][0] == "CMD" and "http://127.0.0.1:8000/readyz" in check["test"][-1]
    assert "COSTRASTERKIT_TOKEN" in check["test"][-1]
    assert check["start_period"] and check["retries"] >= 1


def test_the_token_must_be_given():
    text = (DEPLOY / "compose.yaml").read_text()
    assert re.search(r"COSTRASTERKIT_TOKEN: \$\{COSTRASTERKIT_TOKEN:\?", text)


def test_the_image_serves_on_the_port_compose_expects():
    assert re.search(r"COSTRASTERKIT_PORT=8000\b", (REPO / "Dockerfile").read_text())


def test_nginx_waits_for_healthy_replicas_with_the_shipped_config(services):
    nginx = services["nginx"]
    assert nginx["depends_on"] == {r: {"condition": "service_healthy"} for r in REPLICAS}
    source, target, mode = nginx["volumes"][0].split(":")
    assert (DEPLOY / source).resolve() == DEPLOY / "nginx" / "costrasterkit.conf"
    assert target == "/etc/nginx/conf.d/default.conf" and mode == "ro"
    assert nginx["healthcheck"]["test"][0] == "CMD"
    assert "/healthz" in nginx["healthcheck"]["test"][-1]
    (published,) = nginx["ports"]
    host, host_port, container_port = published.split(":")
    assert host == "127.0.0.1", "published on loopback unless told otherwise"
    conf = (DEPLOY / "nginx" / "costrasterkit.conf").read_text()
    assert re.search(rf"^\s*listen {container_port};", conf, re.M)
    assert f"127.0.0.1:{container_port}" in nginx["healthcheck"]["test"][-1]


def test_nginx_upstream_lists_each_replica_by_its_service_name(services):
    conf = (DEPLOY / "nginx" / "costrasterkit.conf").read_text()
    upstream = re.search(r"^upstream costrasterkit \{(.*?)^\}", conf, re.M | re.S).group(1)
    servers = re.findall(r"^\s*server\s+(\S+?)(?:\s[^;]*)?;", upstream, re.M)
    assert servers == [f"{r}:{services[r]['expose'][0]}" for r in REPLICAS]
