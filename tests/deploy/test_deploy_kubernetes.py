"""deploy/kubernetes/: every manifest valid against the Kubernetes JSON schemas (offline,
the strict schemas kubernetes-validate ships, for KUBERNETES_VERSION), and the fields
that make it work in step with each other and with the service."""

from __future__ import annotations

import re

import kubernetes_validate
import pytest
import yaml

from service.config import Settings
from tests.conftest import REPO

FOLDER = REPO / "deploy" / "kubernetes"
#: The oldest Kubernetes these manifests are meant for (autoscaling/v2, policy/v1 and
#: seccompProfile are all older).
KUBERNETES_VERSION = "1.30"
#: Manifests that show what to create by hand, never applied as they are.
EXAMPLES = {"secret.example.yaml"}
LABELS = {"app.kubernetes.io/name": "costrasterkit", "app.kubernetes.io/component": "api"}


def manifests() -> list[tuple[str, dict]]:
    return [
        (path.name, doc)
        for path in sorted(FOLDER.glob("*.yaml"))
        if path.name != "kustomization.yaml"
        for doc in yaml.safe_load_all(path.read_text())
        if doc
    ]


def one(kind: str) -> dict:
    found = [doc for name, doc in manifests() if doc["kind"] == kind and name not in EXAMPLES]
    assert len(found) == 1, f"expected one {kind}, found {len(found)}"
    return found[0]


@pytest.fixture(scope="module")
def pod() -> dict:
    return one("Deployment")["spec"]["template"]["spec"]


@pytest.fixture(scope="module")
def container(pod) -> dict:
    (found,) = pod["containers"]
    return found


def env_of(container: dict) -> dict:
    return {e["name"]: e.get("value", e.get("valueFrom")) for e in container["env"]}


@pytest.mark.parametrize("name,doc", manifests(), ids=[f"{n}:{d['kind']}" for n, d in manifests()])
def test_manifest_is_valid_for_kubernetes(name, doc):
    try:
        kubernetes_validate.validate(doc, KUBERNETES_VERSION, strict=True)
    except kubernetes_validate.ValidationError as exc:
        where = ".".join(str(p) for p in exc.path)
        pytest.fail(f"{name} ({doc['kind']}) at {where}: {exc.message}")


def test_kustomization_applies_every_manifest_but_the_examples():
    kustomization = yaml.safe_load((FOLDER / "kustomization.yaml").read_text())
    assert kustomization["kind"] == "Kustomization"
    shipped = {p.name for p in FOLDER.glob("*.yaml")} - {"kustomization.yaml"} - EXAMPLES
    assert set(kustomization["resources"]) == shipped
    assert {i["name"] for i in kustomization["images"]} == {
        c["image"] for c in one("Deployment")["spec"]["template"]["spec"]["containers"]
    }


def test_probes_point_at_the_service_health_endpoints(container):
    assert container["livenessProbe"]["httpGet"]["path"] == "/healthz"
    assert container["startupProbe"]["httpGet"]["path"] == "/healthz"
    # /readyz needs the token, which an httpGet probe cannot read from a Secret.
    readiness = " ".join(container["readinessProbe"]["exec"]["command"])
    assert "http://127.0.0.1:8000/readyz" in readiness
    assert "COSTRASTERKIT_TOKEN" in readiness
    startup = container["startupProbe"]
    assert startup["periodSeconds"] * startup["failureThreshold"] >= 180, (
        "a cold numba cache compiles for tens of seconds before anything listens"
    )
    for probe in ("startupProbe", "livenessProbe"):
        assert container[probe]["httpGet"]["port"] == "http"


def test_every_container_has_requests_and_limits(pod):
    for c in pod.get("initContainers", []) + pod["containers"]:
        for kind in ("requests", "limits"):
            assert {"cpu", "memory"} <= set(c["resources"][kind]), (c["name"], kind)


def test_runs_non_root_on_a_read_only_root_with_writable_tmp_and_cache(pod, container):
    assert pod["securityContext"]["runAsNonRoot"] is True
    assert pod["securityContext"]["runAsUser"] != 0
    assert pod["automountServiceAccountToken"] is False
    volumes = {v["name"]: v for v in pod["volumes"]}
    for c in pod.get("initContainers", []) + pod["containers"]:
        assert c["securityContext"]["readOnlyRootFilesystem"] is True
        assert c["securityContext"]["allowPrivilegeEscalation"] is False
        assert c["securityContext"]["capabilities"]["drop"] == ["ALL"]
    mounts = {m["mountPath"]: m for m in container["volumeMounts"]}
    assert "emptyDir" in volumes[mounts["/tmp"]["name"]]
    # The cache folder (landmark tables; numba's kernels, which numba must be able to
    # write even to read them, the package being read-only) is on a writable emptyDir.
    cache = env_of(container)["COSTRASTERKIT_CACHE_DIR"]
    assert "emptyDir" in volumes[mounts[cache]["name"]], f"{cache} is on no emptyDir"
    assert "NUMBA_CACHE_DIR" not in env_of(container)  # the service chooses it


def test_environment_is_the_service_settings(container):
    env = env_of(container)
    assert env["COSTRASTERKIT_HOST"] == "0.0.0.0"
    assert env["COSTRASTERKIT_TOKEN"]["secretKeyRef"]["name"] == "costrasterkit-token"
    fields = set(Settings.model_fields)
    for name in env:
        if name.startswith("COSTRASTERKIT_"):
            assert name.removeprefix("COSTRASTERKIT_").lower() in fields, name
    (port,) = container["ports"]
    assert port == {
        "name": "http",
        "containerPort": int(env["COSTRASTERKIT_PORT"]),
        "protocol": "TCP",
    }
    mounts = {m["mountPath"]: m for m in container["volumeMounts"]}
    assert mounts[env["COSTRASTERKIT_RASTERS"]]["readOnly"] is True
    # The object-storage alternative is there, commented out (not available yet).
    text = (FOLDER / "deployment.yaml").read_text()
    assert re.search(r"^\s*# .*COSTRASTERKIT_RASTERS.*s3://", text, re.M)
    assert re.search(r"^\s*# .*AWS_SECRET_ACCESS_KEY", text, re.M)


def test_shutdown_fits_in_the_grace_period(pod, container):
    pre_stop = container["lifecycle"]["preStop"]["exec"]["command"]
    assert pre_stop[0] == "sleep"
    budget = int(pre_stop[1]) + Settings().graceful_shutdown_s
    assert pod["terminationGracePeriodSeconds"] > budget


def test_selectors_match_the_deployment():
    deployment = one("Deployment")
    selector = deployment["spec"]["selector"]["matchLabels"]
    assert selector == LABELS
    assert selector.items() <= deployment["spec"]["template"]["metadata"]["labels"].items()
    assert "replicas" not in deployment["spec"], "the HPA owns the replica count"
    assert one("PodDisruptionBudget")["spec"]["selector"]["matchLabels"] == selector
    service = one("Service")
    assert service["spec"]["selector"] == selector
    assert {p["targetPort"] for p in service["spec"]["ports"]} == {"http"}
    hpa = one("HorizontalPodAutoscaler")
    assert hpa["apiVersion"] == "autoscaling/v2"
    assert hpa["spec"]["scaleTargetRef"] == {
        "apiVersion": "apps/v1",
        "kind": "Deployment",
        "name": deployment["metadata"]["name"],
    }
    assert hpa["spec"]["minReplicas"] >= 2  # so the PDB's one disruption leaves one pod
    claim = one("PersistentVolumeClaim")["metadata"]["name"]
    volumes = deployment["spec"]["template"]["spec"]["volumes"]
    assert claim in {v.get("persistentVolumeClaim", {}).get("claimName") for v in volumes}


def test_secret_examples_are_the_names_the_deployment_reads(container):
    examples = {doc["metadata"]["name"]: doc for name, doc in manifests() if name in EXAMPLES}
    token = env_of(container)["COSTRASTERKIT_TOKEN"]["secretKeyRef"]
    assert token["key"] in examples[token["name"]]["stringData"]
    assert "costrasterkit-s3" in examples
