"""deploy/nginx/costrasterkit.conf in a real nginx in front of two real service processes:
a replica killed mid-run costs no request, and hashing by the routing key keeps the
successive time steps of a unit on the replica that holds its search tree.

The shipped file is used as it is, but for its two `server` lines and its `listen` port
(the round-robin variant, made here only for comparison, also drops the `hash` line).
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import httpx
import numpy as np
import pytest
from scipy import ndimage

from tests.conftest import ORIGIN, write_raster
from tests.deploy.deploy_helpers import (
    AUTH,
    RASTER,
    Nginx,
    Replica,
    free_port,
    shipped_config,
)

CELLS, RES_M = 300, 10.0  # 3 km x 3 km
UNITS_PER_DESTINATION, DESTINATIONS, STEPS = 2, 12, 6
STEP = {"time_step_s": 60.0, "max_speed_mps": 2.0}  # at most 120 m a step


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")


@pytest.fixture(scope="module")
def nginx_binary() -> str:
    # /usr/sbin is not on every user's PATH.
    found = shutil.which("nginx") or shutil.which("nginx", path="/usr/sbin")
    if found is None:
        message = (
            "no nginx (Debian package `nginx`, /usr/sbin/nginx): `make test` installs "
            "it with apt-get when run as root"
        )
        if _in_ci():
            pytest.fail(message)
        pytest.skip(message)
    return found


# -- the service behind two nginx, and simulated units ----------------------------------


def terrain() -> np.ndarray:
    """300 x 300 cells of smoothly varied cost 5..75 with grain: every route is a search."""
    rng = np.random.default_rng(13)
    hills = ndimage.gaussian_filter(rng.random((CELLS, CELLS)), sigma=8)
    hills = (hills - hills.min()) / (hills.max() - hills.min())
    return (5 + 60 * hills + rng.integers(0, 11, (CELLS, CELLS))).astype(np.uint8)


@pytest.fixture(scope="module")
def deployment(nginx_binary, tmp_path_factory):
    """Two replicas; nginx with the shipped config (``hash``) and a round-robin twin."""
    root = tmp_path_factory.mktemp("deploy")
    rasters = root / "rasters"
    rasters.mkdir()
    write_raster(rasters / f"{RASTER}.tif", terrain(), res=(RES_M, RES_M))
    replicas = []
    try:
        for i in (1, 2):  # one after the other: the first fills the numba cache
            replicas.append(Replica(rasters, root / f"replica-{i}.log"))
            replicas[-1].wait_ready()
        servers = [r.address for r in replicas]
        hashed_port, round_robin_port = free_port(), free_port()
        with (
            Nginx(
                nginx_binary, root / "nginx-hash", shipped_config(servers, hashed_port), hashed_port
            ) as hashed,
            Nginx(
                nginx_binary,
                root / "nginx-rr",
                shipped_config(servers, round_robin_port, "round_robin"),
                round_robin_port,
            ) as round_robin,
        ):
            yield {"replicas": replicas, "hashed": hashed, "round_robin": round_robin}
    finally:
        for replica in replicas:
            replica.stop()


@dataclass
class Run:
    """What one drive of the units saw."""

    requests: int = 0
    failures: list = field(default_factory=list)
    arrived: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


def units(seed: int) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """(start, destination) pairs: DESTINATIONS way points, UNITS_PER_DESTINATION units
    each, every start at least 1.5 km from its way point (more than STEPS steps)."""
    rng = np.random.default_rng(seed)
    x0, y0, side = ORIGIN[0], ORIGIN[1], CELLS * RES_M

    def point() -> tuple[float, float]:
        return (
            round(x0 + rng.uniform(100, side - 100), 1),
            round(y0 - rng.uniform(100, side - 100), 1),
        )

    pairs = []
    for _ in range(DESTINATIONS):
        destination = point()
        for _ in range(UNITS_PER_DESTINATION):
            start = point()
            while math.dist(start, destination) < 1500:
                start = point()
            pairs.append((start, destination))
    return pairs


def drive(base_url: str, pairs, on_request=None, threads: int = 6) -> Run:
    """Each unit asks for STEPS time steps toward its way point, moving to each answer's
    position, with the routing key the shipped config hashes."""
    run = Run()

    def walk(pair) -> None:
        position, destination = pair
        key = f"{RASTER}/{destination[0]},{destination[1]}"
        headers = {**AUTH, "X-Costrasterkit-Route-Key": key}
        with httpx.Client(base_url=base_url, timeout=30) as client:
            for _ in range(STEPS):
                body = {"start": list(position), "destination": list(destination), **STEP}
                try:
                    r = client.post(f"/rasters/{RASTER}/resistance", json=body, headers=headers)
                    failure = None if r.status_code == 200 else f"{r.status_code} {r.text}"
                except httpx.HTTPError as exc:
                    failure = repr(exc)
                with run.lock:
                    run.requests += 1
                    count = run.requests
                    if failure:
                        run.failures.append(failure)
                if on_request is not None:
                    on_request(count)
                if failure:
                    return
                answer = r.json()
                position = tuple(answer["position"])
                if answer["reached_destination"]:
                    with run.lock:
                        run.arrived += 1
                    return

    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(walk, pairs))
    return run


def hit_ratio(replicas, before) -> tuple[float, int, int]:
    """Hits / (hits + misses) of both replicas since ``before``."""
    after = [r.route_cache() for r in replicas]
    hits = sum(a[0] - b[0] for a, b in zip(after, before))
    misses = sum(a[1] - b[1] for a, b in zip(after, before))
    return hits / (hits + misses), hits, misses


# -- tests ------------------------------------------------------------------------------


def test_shipped_config_passes_nginx_t(nginx_binary, tmp_path):
    site = shipped_config(["127.0.0.1:1", "127.0.0.1:2"], free_port())
    Nginx(nginx_binary, tmp_path / "nginx", site, 0).check()


def test_errors_nginx_makes_are_in_the_service_error_body(nginx_binary, tmp_path):
    """Too large a body, and no replica answering, come back as ``{"detail", "code"}``."""
    port = free_port()
    nobody = [f"127.0.0.1:{free_port()}", f"127.0.0.1:{free_port()}"]  # nothing listens
    with Nginx(nginx_binary, tmp_path / "nginx", shipped_config(nobody, port), port) as nginx:
        path = f"/rasters/{RASTER}/resistance"
        r = httpx.post(nginx.url + path, content=b"x" * 2_000_001, headers=AUTH, timeout=10)
        assert r.status_code == 413 and r.json()["code"] == "request_too_large"
        r = httpx.post(nginx.url + path, json={}, headers=AUTH, timeout=10)
        assert r.status_code == 503 and r.json()["code"] == "unavailable"
        assert r.headers["retry-after"] == "5"
        # nginx writes the access log line after the answer: wait for the 503's line.
        deadline = time.monotonic() + 5
        while not [row for row in nginx.access_log() if row["status"] == 503]:
            assert time.monotonic() < deadline, "nginx logged no 503"
            time.sleep(0.05)
        row = [row for row in nginx.access_log() if row["status"] == 503][-1]
        assert len(row["upstreams"]) == 2, "both replicas should have been tried"


def test_hashing_by_route_key_beats_round_robin_on_the_reuse_cache(deployment, capsys):
    replicas = deployment["replicas"]
    ratios = {}
    # Each drive has way points of its own, so no tree of one serves the other.
    for seed, name in ((1, "hashed"), (2, "round_robin")):
        before = [r.route_cache() for r in replicas]
        run = drive(deployment[name].url, units(seed))
        assert run.failures == [], run.failures[:3]
        assert run.requests > DESTINATIONS * UNITS_PER_DESTINATION * 2
        ratios[name] = hit_ratio(replicas, before)
    with capsys.disabled():
        print(
            "\nroute-cache hit ratio through nginx: "
            + ", ".join(
                f"{name} {ratio:.3f} ({hits} hits, {misses} misses)"
                for name, (ratio, hits, misses) in ratios.items()
            )
        )
    assert ratios["hashed"][0] > ratios["round_robin"][0]
    # Hashed, each unit searches about once (its first step); round robin, about once on
    # each replica.
    assert ratios["hashed"][2] < ratios["round_robin"][2]
    # Both replicas had a share of the keys.
    keys = {}
    for row in deployment["hashed"].access_log():
        keys.setdefault(row["upstreams"][-1], set()).add(row["key"])
    assert set(keys) == {r.address for r in replicas}, keys.keys()
    assert all(len(keys[a].intersection(keys[b])) == 0 for a in keys for b in keys if a != b)


def test_a_replica_killed_mid_run_costs_no_request(deployment, capsys):
    """Runs after the hashing test (it kills replica 2 for good)."""
    victim, survivor = deployment["replicas"][1], deployment["replicas"][0]
    nginx = deployment["hashed"]
    logged_before = len(nginx.access_log())
    pairs = units(3)
    kill_at = len(pairs) * STEPS // 3
    killed = threading.Event()

    def maybe_kill(count: int) -> None:
        if count == kill_at and not killed.is_set():
            killed.set()
            victim.stop(signal.SIGKILL)  # harsh: in-flight requests are cut off

    run = drive(nginx.url, pairs, on_request=maybe_kill)
    assert killed.is_set()
    assert run.failures == [], run.failures[:3]
    assert run.requests > kill_at * 2
    rows = nginx.access_log()[logged_before:]
    assert all(row["status"] == 200 for row in rows)
    served_by = [row["upstreams"][-1] for row in rows]
    retried = [i for i, row in enumerate(rows) if len(row["upstreams"]) > 1]
    assert retried, "no request was retried: the kill met no request for that replica"
    assert all(
        rows[i]["upstreams"][0] == victim.address and rows[i]["upstreams"][-1] == survivor.address
        for i in retried
    )
    assert set(served_by[retried[0] :]) == {survivor.address}
    assert survivor.process.poll() is None
    with capsys.disabled():
        print(
            f"\nreplica killed (SIGKILL) after {kill_at} of {run.requests} requests: "
            f"{len(run.failures)} failed, {len(retried)} retried on the other replica"
        )
