"""First vs second request per endpoint, on a server started with an empty numba cache.

Starts ``costrasterkit serve`` (default rasters) as a subprocess with ``NUMBA_CACHE_DIR``
an empty temporary folder, so every kernel the warm-up does not cover compiles on its
first request. Prints how long ``/healthz`` (liveness) and ``/readyz`` (ready: warm) took
to answer, then per request kind the first request's latency, the second's (other end
points of the same kind, so neither the reuse cache nor a search tree helps it) and the
ratio. ``--signatures`` instead runs in-process: it warms up, then lists the numba
specialisations each request kind still compiles (none, when the warm-up covers them).

    python -m bench.bench_first_request [--signatures] [--keep-cache DIR]

Loopback only; one request at a time.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
R = "/rasters/goteborg"
# Two end point pairs (the README's, and another across the same land): the second
# request of a kind uses the other pair, so it searches as much as the first.
A = {"start": [314575, 6405775], "destination": [319575, 6395775]}
B = {"start": [315025, 6405275], "destination": [319075, 6396275]}
OBSERVER = [{"point": [316575, 6400775], "range_m": 3000}]
OBSERVER_B = [{"point": [316075, 6401275], "range_m": 3000}]
STEP = {"time_step_s": 60, "max_speed_mps": 4}
# Off the cell centres (slope-true distance from exact points joins over the ground).
PA = {"start": [314561.3, 6405790.7], "destination": [319590.2, 6395760.9]}
PB = {"start": [315012.8, 6405262.1], "destination": [319087.4, 6396288.6]}
SLOPE = {**STEP, "slope_distance": True}


def kinds() -> list[tuple[str, str, str, dict, dict]]:
    """``(label, method, path, first body or query, second)``."""
    return [
        ("resistance (first step)", "POST", f"{R}/resistance", {**A, **STEP}, {**B, **STEP}),
        (
            "resistance straight",
            "POST",
            f"{R}/resistance",
            {**A, **STEP, "path": "straight"},
            {**B, **STEP, "path": "straight"},
        ),
        (
            "resistance corner_cutting",
            "POST",
            f"{R}/resistance",
            {**A, **STEP, "corner_cutting": True},
            {**B, **STEP, "corner_cutting": True},
        ),
        (
            "resistance 16 neighbours",
            "POST",
            f"{R}/resistance",
            {**A, **STEP, "neighbours": 16},
            {**B, **STEP, "neighbours": 16},
        ),
        (
            "resistance slope_distance",
            "POST",
            f"{R}/resistance",
            {**A, **STEP, "slope_distance": True},
            {**B, **STEP, "slope_distance": True},
        ),
        (
            "resistance then",
            "POST",
            f"{R}/resistance",
            {**A, **STEP, "then": [[316075, 6401275]], "time_step_s": 3000},
            {**B, **STEP, "then": [[316575, 6400775]], "time_step_s": 3000},
        ),
        (
            "resistance batch (2)",
            "POST",
            f"{R}/resistance/batch",
            {"queries": [{**A, **STEP}, {**B, **STEP}]},
            {
                "queries": [
                    {**B, **STEP, "corner_cutting": True},
                    {**A, **STEP, "corner_cutting": True},
                ]
            },
        ),
        (
            "resistance GET",
            "GET",
            f"{R}/resistance",
            {"start": "314575,6405775", "destination": "316075,6401275", **STEP},
            {"start": "315025,6405275", "destination": "316575,6400775", **STEP},
        ),
        ("route", "POST", f"{R}/route", {**A, "max_speed_mps": 4}, {**B, "max_speed_mps": 4}),
        (
            "route geojson",
            "POST",
            f"{R}/route",
            {**A, "format": "geojson"},
            {**B, "format": "geojson"},
        ),
        (
            "resistance slope_distance from points",
            "POST",
            f"{R}/resistance",
            {**PA, **SLOPE},
            {**PB, **SLOPE},
        ),
        (
            "resistance slope_distance 16 from points",
            "POST",
            f"{R}/resistance",
            {**PA, **SLOPE, "neighbours": 16},
            {**PB, **SLOPE, "neighbours": 16},
        ),
        (
            "resistance straight slope_distance",
            "POST",
            f"{R}/resistance",
            {**PA, **SLOPE, "path": "straight"},
            {**PB, **SLOPE, "path": "straight"},
        ),
        (
            "waypoints slope_distance alternatives from points",
            "POST",
            f"{R}/waypoints",
            {**PA, "slope_distance": True, "epsilon_m": 50, "alternatives": 2},
            {**PB, "slope_distance": True, "epsilon_m": 50, "alternatives": 2},
        ),
        (
            "route slope_distance",
            "POST",
            f"{R}/route",
            {**A, "slope_distance": True},
            {**B, "slope_distance": True},
        ),
        (
            "route 16 neighbours",
            "POST",
            f"{R}/route",
            {**A, "neighbours": 16},
            {**B, "neighbours": 16},
        ),
        ("waypoints", "POST", f"{R}/waypoints", {**A, "epsilon_m": 50}, {**B, "epsilon_m": 50}),
        (
            "alternatives k=3",
            "POST",
            f"{R}/waypoints",
            {**A, "epsilon_m": 50, "alternatives": 3},
            {**B, "epsilon_m": 50, "alternatives": 3},
        ),
        ("line", "POST", f"{R}/line", A, B),
        (
            "path/check",
            "POST",
            f"{R}/path/check",
            {"waypoints": [[314575, 6405775], [306575, 6398775]], "max_speed_mps": 4},
            {"waypoints": [[315025, 6405275], [306575, 6398775]], "max_speed_mps": 4},
        ),
        ("viewshed", "POST", f"{R}/viewshed", {"observers": OBSERVER}, {"observers": OBSERVER_B}),
        (
            "route/concealed",
            "POST",
            f"{R}/route/concealed",
            {**A, "observers": OBSERVER},
            {**B, "observers": OBSERVER_B},
        ),
        (
            "isochrone",
            "POST",
            f"{R}/isochrone",
            {"point": A["start"], "max_speed_mps": 4, "times_s": [600]},
            {"point": B["start"], "max_speed_mps": 4, "times_s": [600]},
        ),
        (
            "cost-distance",
            "POST",
            f"{R}/cost-distance",
            {"sources": [A["start"]], "max_cost_m": 5000},
            {"sources": [B["start"]], "max_cost_m": 5000},
        ),
        ("layer stack route", "POST", "/rasters/goteborg-tracked/route", A, B),
        (
            "objective route (layer slope)",
            "POST",
            "/rasters/goteborg-tracked/route",
            {**A, "objective": {"time": 1, "layer": {"slope": 0.05}}},
            {**B, "objective": {"time": 1, "layer": {"slope": 0.05}}},
        ),
        (
            "helsinki route (small, no landmarks)",
            "POST",
            "/rasters/helsinki/route",
            {"start": [100, 100], "destination": [400, 700], "crs": "pixel"},
            {"start": [120, 100], "destination": [400, 650], "crs": "pixel"},
        ),
        ("preview.png", "GET", f"{R}/preview.png", {"width": 256}, {"width": 300}),
    ]


def _call(client: httpx.Client, method: str, path: str, payload: dict) -> tuple[float, int]:
    began = time.perf_counter()
    if method == "GET":
        r = client.get(path, params=payload)
    else:
        r = client.post(path, json=payload)
    return time.perf_counter() - began, r.status_code


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def served(numba_cache: str, cache: str) -> None:
    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    env = {
        **os.environ,
        "NUMBA_CACHE_DIR": numba_cache,
        "COSTRASTERKIT_CACHE_DIR": cache,
        "COSTRASTERKIT_ACCESS_LOG": "false",
        # Every query searches: a tree cached by an earlier kind would flatter its first.
        "COSTRASTERKIT_ROUTE_CACHE_BYTES": "0",
        "PYTHONPATH": str(REPO),
    }
    log = tempfile.TemporaryFile()
    began = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "service.cli", "serve", "--port", str(port)],
        env=env,
        cwd=REPO,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        marks = {}
        with httpx.Client(base_url=url, timeout=300) as client:
            while "ready" not in marks and time.monotonic() - began < 900:
                if proc.poll() is not None:
                    log.seek(0)
                    sys.exit(f"server exited:\n{log.read().decode()[-3000:]}")
                for name, path in (("healthz", "/healthz"), ("ready", "/readyz")):
                    if name in marks:
                        continue
                    try:
                        if client.get(path, timeout=2).status_code == 200:
                            marks[name] = time.monotonic() - began
                    except httpx.HTTPError:
                        pass
                time.sleep(0.05)
            print(f"process start -> /healthz 200: {marks.get('healthz', float('nan')):6.2f} s")
            print(f"process start -> /readyz 200:  {marks.get('ready', float('nan')):6.2f} s")
            print(f"\n{'request':40s} {'first ms':>9s} {'second ms':>10s} {'ratio':>6s}")
            for label, method, path, first, second in kinds():
                t1, s1 = _call(client, method, path, first)
                t2, s2 = _call(client, method, path, second)
                flag = "" if s1 == s2 == 200 else f"  (status {s1}, {s2})"
                print(f"{label:40s} {t1 * 1e3:9.1f} {t2 * 1e3:10.1f} {t1 / t2:6.2f}{flag}")
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)


def _snapshot() -> dict[str, set]:
    """Every numba dispatcher of the service and the signatures it has compiled or loaded."""
    import numba

    found = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith("service."):
            continue
        for attr, value in vars(module).items():
            if isinstance(value, numba.core.registry.CPUDispatcher):
                found[f"{value.py_func.__module__}.{attr}"] = set(value.signatures)
    return found


#: A unit's next step, read off the tree its first step's search saved: with the route
#: cache on, after the first kind has searched from A and B (not in :func:`served`, whose
#: cache is off so that every kind searches).
NEXT_STEP = ("resistance, next step", "POST", f"{R}/resistance", {**A, **STEP}, {**B, **STEP})


def compiled_per_kind(client: httpx.Client):
    """Yield ``(label, first ms, statuses, {kernel: new signatures})`` per request kind
    (and :data:`NEXT_STEP`; ``client``'s server keeps its route cache)."""
    before = _snapshot()
    for label, method, path, first, second in [*kinds(), NEXT_STEP]:
        t1, s1 = _call(client, method, path, first)
        _t2, s2 = _call(client, method, path, second)
        after = _snapshot()
        new = {k: v - before.get(k, set()) for k, v in after.items()}
        yield label, t1 * 1e3, (s1, s2), {k: v for k, v in new.items() if v}
        before = after


def signatures() -> None:
    """In-process: which specialisations does each request kind compile after warm-up?"""
    sys.path.insert(0, str(REPO))
    from service.config import Settings
    from service.engine.warm import warm_up
    from tests.conftest import Server

    began = time.perf_counter()
    warm_up()
    print(f"warm_up: {time.perf_counter() - began:.1f} s")
    with (
        Server(Settings(warm_kernels=False)) as server,
        httpx.Client(base_url=server.url, timeout=300) as client,
    ):
        for label, ms, statuses, new in compiled_per_kind(client):
            print(f"{label:40s} {ms:8.1f} ms  status {statuses}  compiled: {new or 'nothing'}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--signatures", action="store_true", help="list what compiles, in-process")
    p.add_argument("--keep-cache", help="use this numba cache folder (default: a new empty one)")
    args = p.parse_args()
    if args.signatures:
        signatures()
        return
    with tempfile.TemporaryDirectory() as empty, tempfile.TemporaryDirectory() as cache:
        print(f"numba cache: {args.keep_cache or 'empty (' + empty + ')'}")
        served(args.keep_cache or empty, cache)


if __name__ == "__main__":
    main()
