"""Routes on a scenario (10 obstacles) beside the base raster, and PUT-to-first-answer.

    python -m bench.bench_scenarios [--queries 10]   (as a module: bench/http.py is no stdlib)

On the shipped goteborg raster (landmark tables built first, as the service does):
the same cold route queries (fresh destinations: no reuse cache) on the base raster and
on three scenarios of 10 obstacles each: one that only closes ground (``no_go``, the
base's landmark tables still bound exactly), one that opens some (``go``: the tables
customised to it in the background, waited for before its routes are timed),
and one that slows ground (``add 20``: landmarks and component labels of the base).
Prints medians, the ratios, the time from applying the scenario to its first answer
(derive + component labels + one route) and the bytes each scenario holds.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from service.engine.router import RouterConfig
from service.raster.book import obstacle_of
from service.raster.files import load_raster
from service.raster.scenario import derive
from tests.calls import route
from tests.raster.test_scenarios_memory import private_kib

RASTER = Path(__file__).resolve().parents[1] / "rasters" / "goteborg.tif"
START = (314575.0, 6405775.0)


def obstacles(raster, effect: str, rng) -> list[dict]:
    """10 polygons of ~200 m across, inside the raster."""
    (x0, x1), (y0, y1) = (
        sorted((raster.bounds[0], raster.bounds[2])),
        sorted((raster.bounds[1], raster.bounds[3])),
    )
    found = []
    for i in range(10):
        x, y = rng.uniform(x0 + 2000, x1 - 2000), rng.uniform(y0 + 2000, y1 - 2000)
        ring = [[x, y], [x + 200, y], [x + 200, y + 200], [x, y + 200], [x, y]]
        found.append(
            {
                "id": f"o{i}",
                "geometry": {"type": "Polygon", "coordinates": [ring]},
                "effect": effect,
            }
        )
    return found


def timed_routes(raster, destinations) -> list[float]:
    times = []
    for dest in destinations:
        began = time.perf_counter()
        try:
            route(raster, START, dest)
        except ValueError:
            pass  # an obstacle may close a destination off
        times.append((time.perf_counter() - began) * 1000)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=10)
    count = parser.parse_args().queries
    base = load_raster(RASTER, routing=RouterConfig())
    began = time.perf_counter()
    base.router.preprocess()
    print(f"base landmark tables: {time.perf_counter() - began:.1f} s")
    rng = np.random.default_rng(15)
    labels = base.components(False)
    start_cell = (~base.transform) @ START
    home = labels[int(start_cell[1]), int(start_cell[0])]
    passable = np.argwhere(labels == home)  # destinations the start reaches
    picks = passable[rng.choice(len(passable), size=count * 6, replace=False)]
    cells = [tuple(p) for p in picks]
    as_xy = [base.transform @ (c + 0.5, r + 0.5) for r, c in cells]
    route(base, START, as_xy[-1])  # compile and label once
    base_ms = statistics.median(timed_routes(base, as_xy[:count]))
    print(f"base raster: median {base_ms:.1f} ms over {count} cold routes")
    for n, effect in enumerate(("no_go", "go", {"add": 20})):
        specs = obstacles(base, effect, rng)
        began = time.perf_counter()
        derived = derive(base, [obstacle_of(s) for s in specs], 10**7)
        try:
            route(derived.raster, START, as_xy[count * (n + 1)])
        except ValueError:
            pass
        first_ms = (time.perf_counter() - began) * 1000
        ready = ""
        if derived.landmarks == "customised":  # routes below on the customised tables
            derived.wait_landmarks(120)
            ready = f"tables customised {time.perf_counter() - began:.2f} s after the PUT; "
        ms = statistics.median(
            timed_routes(derived.raster, as_xy[count * (n + 2) : count * (n + 3)])
        )
        same = statistics.median(timed_routes(base, as_xy[count * (n + 2) : count * (n + 3)]))
        print(
            f"scenario {str(effect):11s} (landmarks {derived.landmarks}): median {ms:.1f} ms "
            "vs base "
            f"{same:.1f} ms on the same queries (ratio {ms / same:.2f}); {ready}"
            f"apply-to-first-answer {first_ms:.0f} ms; {derived.cells_changed} cells changed; "
            f"{derived.nbytes / 1e6:.2f} MB held by construction (copied pages "
            f"{derived.private_pages * 4} KiB, measured copied "
            f"{private_kib(derived.raster.values) + private_kib(derived.raster.no_go)} KiB; "
            f"labels shared: {derived.shares_labels}); raster values "
            f"{base.values.nbytes / 1e6:.1f} MB"
        )


def over_http(specs: list[dict], runs: int = 5) -> None:
    """PUT a 10-obstacle scenario through a real uvicorn, then its first route: medians."""
    import tempfile

    import httpx

    from service.config import Settings
    from tests.conftest import Server

    dest = (319575.0, 6395775.0)
    with tempfile.TemporaryDirectory() as state:
        settings = Settings(rasters=RASTER.parent, state_dir=Path(state), access_log=False)
        with Server(settings) as server, httpx.Client(base_url=server.url, timeout=60) as api:
            put_ms, first_ms = [], []
            for run in range(runs):
                url = f"/rasters/goteborg/scenarios/bench-{run}"
                began = time.perf_counter()
                assert api.put(url, json={"obstacles": specs}).status_code == 200
                put_ms.append((time.perf_counter() - began) * 1000)
                body = {"start": list(START), "destination": list(dest), "scenario": f"bench-{run}"}
                began = time.perf_counter()
                api.post("/rasters/goteborg/route", json=body)
                first_ms.append((time.perf_counter() - began) * 1000)
    print(
        f"over HTTP: PUT (10 obstacles, stored) median {statistics.median(put_ms):.0f} ms, "
        f"then the first route on it {statistics.median(first_ms):.0f} ms "
        f"(PUT to first answer {statistics.median(put_ms) + statistics.median(first_ms):.0f} ms)"
    )


if __name__ == "__main__":
    main()
    over_http(obstacles(load_raster(RASTER), "no_go", np.random.default_rng(15)))
