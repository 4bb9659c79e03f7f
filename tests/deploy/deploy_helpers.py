"""A real nginx and real service processes for tests/test_deploy_nginx.py: the shipped
nginx configuration with a test's upstreams and port, each under a folder of its own."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.conftest import REPO

SHIPPED = REPO / "deploy" / "nginx" / "costrasterkit.conf"
TOKEN = "deploy-test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
RASTER = "terrain"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def shipped_config(servers: list[str], listen_port: int, balancing: str = "hash") -> str:
    """The shipped file with ``servers`` as its upstream lines and ``listen_port``;
    ``balancing="round_robin"`` also drops the ``hash`` line."""
    text = SHIPPED.read_text()
    server_line = re.compile(r"^(\s*)server\s+\S+:\d+(\s[^;]*)?;\n", re.M)
    found = list(server_line.finditer(text))
    assert len(found) == 2, "the shipped upstream should list two replicas"
    indent, params = found[0].group(1), found[0].group(2) or ""
    ours = "".join(f"{indent}server {s}{params};\n" for s in servers)
    text = (
        text[: found[0].start()]
        + ours
        + text[found[0].end() : found[1].start()]
        + text[found[1].end() :]
    )
    text, n = re.subn(
        r"^(\s*)listen\s+8080;", rf"\1listen 127.0.0.1:{listen_port};", text, flags=re.M
    )
    assert n == 1, "the shipped server should listen on 8080"
    if balancing == "round_robin":
        text, n = re.subn(r"^\s*hash\s+\$routing_key\s+consistent;\n", "", text, flags=re.M)
        assert n == 1, "the shipped upstream should hash by $routing_key"
    return text


class Nginx:
    """A foreground nginx on a loopback port, everything under its own folder."""

    LOG = (
        '$request_method $uri $status key="$routing_key" upstream="$upstream_addr" '
        'upstream_status="$upstream_status"'
    )

    def __init__(self, binary: str, folder: Path, site: str, port: int) -> None:
        self.binary, self.folder, self.port = binary, folder, port
        self.url = f"http://127.0.0.1:{port}"
        folder.mkdir(parents=True)
        (folder / "costrasterkit.conf").write_text(site)
        temp = "\n".join(
            f"    {kind}_temp_path {folder / kind};"
            for kind in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi")
        )
        # A root master would run its worker as `nobody`, which cannot enter pytest's
        # 0700 temporary folders.
        user = "user root;\n" if os.geteuid() == 0 else ""
        (folder / "nginx.conf").write_text(
            f"{user}worker_processes 1;\npid {folder / 'nginx.pid'};\n"
            f"error_log {folder / 'error.log'} warn;\nevents {{ worker_connections 512; }}\n"
            f"http {{\n{temp}\n    log_format upstreams '{self.LOG}';\n"
            f"    access_log {folder / 'access.log'} upstreams;\n"
            f"    include {folder / 'costrasterkit.conf'};\n}}\n"
        )
        self.args = [
            binary,
            "-p",
            str(folder),
            "-c",
            str(folder / "nginx.conf"),
            "-e",
            str(folder / "error.log"),
        ]

    def check(self) -> None:
        done = subprocess.run([*self.args, "-t"], capture_output=True, text=True, timeout=30)
        assert done.returncode == 0, done.stderr
        assert "[warn]" not in done.stderr, done.stderr

    def __enter__(self) -> Nginx:
        self.check()
        self.process = subprocess.Popen(
            [*self.args, "-g", "daemon off;"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        _wait_for_port(self.port, self.process, self.folder / "error.log", 20)
        return self

    def __exit__(self, *exc) -> None:
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()

    def access_log(self) -> list[dict]:
        pattern = re.compile(
            r'(\S+) (\S+) (\d+) key="([^"]*)" upstream="([^"]*)" '
            r'upstream_status="([^"]*)"'
        )
        rows = []
        for line in (self.folder / "access.log").read_text().splitlines():
            method, uri, status, key, upstream, upstream_status = pattern.match(line).groups()
            rows.append(
                {
                    "method": method,
                    "uri": uri,
                    "status": int(status),
                    "key": key,
                    "upstreams": upstream.split(", "),
                    "upstream_statuses": upstream_status.split(", "),
                }
            )
        return rows


class Replica:
    """``python -m service.cli serve`` in a subprocess, on a free loopback port."""

    def __init__(self, rasters: Path, log: Path) -> None:
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.url = f"http://{self.address}"
        self.log = log
        env = {**os.environ, "COSTRASTERKIT_TOKEN": TOKEN, "COSTRASTERKIT_ACCESS_LOG": "false"}
        with open(log, "wb") as out:
            self.process = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "service.cli",
                    "serve",
                    "--rasters",
                    str(rasters),
                    "--port",
                    str(self.port),
                ],
                cwd=REPO,
                env=env,
                stdout=out,
                stderr=subprocess.STDOUT,
            )

    def wait_ready(self, timeout_s: float = 240) -> None:
        """Until ``/readyz`` says ready (a cold numba cache compiles every kernel first)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"replica exited: {self.log.read_text()[-2000:]}")
            try:
                if httpx.get(self.url + "/readyz", headers=AUTH, timeout=2).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.1)
        raise RuntimeError(f"replica not ready in {timeout_s} s: {self.log.read_text()[-2000:]}")

    def route_cache(self) -> tuple[int, int]:
        """(hits, misses) of the reuse cache, from ``/metrics``."""
        text = httpx.get(self.url + "/metrics", headers=AUTH, timeout=10).text

        def value(name: str) -> int:
            found = re.search(
                rf'^costrasterkit_route_cache_{name}{{raster="{RASTER}"}} (\S+)$', text, re.M
            )
            assert found, f"no costrasterkit_route_cache_{name} for {RASTER} in /metrics"
            return int(float(found.group(1)))

        return value("hits"), value("misses")

    def stop(self, sig: int = signal.SIGTERM) -> None:
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def _wait_for_port(port: int, process: subprocess.Popen, log: Path, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"nginx exited: {log.read_text() if log.exists() else ''}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError(f"nginx did not listen on {port} in {timeout_s} s")
