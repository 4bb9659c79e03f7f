"""Routes with an objective beside the plain route on Göteborg, and the objective's parts.

    python -m bench.bench_objective [--queries 10]

On ``goteborg-infantry`` (the shipped Göteborg stack composed with the infantry profile;
landmark tables built first, as the service does): the same cold route queries (fresh
destinations: no reuse cache) as plain routes (ALT), with the objective of time alone
(``time: 2``: the same router, its cost scaled), with ``layer: {slope: 0.05}`` (a
per-cell grid, plain octile A*), and with an observer's exposure added (viewshed, then
the same). Prints medians, the ratios to the plain route (the objective's grid already
made, as for every request after its first), the time to make an objective's grid
(multiplier, positivity check, viewshed: once per raster and objective, then kept), and
a unit stepping with it toward one destination (its router's tree answers).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from service.engine.router import RouterConfig
from service.ops.endpoints import locate
from service.ops.objective import objective_grid
from service.ops.options import Exposure, Limits, Objective, Observer, RouteOptions
from service.raster.stacks import compose_stack, load_profiles
from tests.calls import route

RASTERS = Path(__file__).resolve().parents[1] / "rasters"
START = (314575.0, 6405775.0)
OBSERVER = Observer((316575.0, 6400775.0))
OBJECTIVES = {
    "time 2 (router, scaled)": Objective(time=2.0),
    "slope 0.05": Objective(layers=(("slope", 0.05),)),
    "exposure 5 + slope 0.05": Objective(
        exposure=Exposure((OBSERVER,), 5.0), layers=(("slope", 0.05),)
    ),
}


def stepping(raster, dest, objective, steps: int = 10) -> float:
    """Median ms of the routes from points along the route toward ``dest`` (a unit that
    re-plans each step): after the first, read off the objective's router's tree."""
    first = route(raster, START, dest, objective=objective)["path"]
    times = []
    for point in first[1 : steps + 1]:
        began = time.perf_counter()
        route(raster, point, dest, objective=objective)
        times.append((time.perf_counter() - began) * 1000)
    return statistics.median(times)


def timed(raster, destinations, objective) -> list[float]:
    times = []
    for dest in destinations:
        began = time.perf_counter()
        route(raster, START, dest, objective=objective)
        times.append((time.perf_counter() - began) * 1000)
    return times


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=10)
    count = parser.parse_args(argv).queries
    profiles = [p for p in load_profiles(RASTERS / "profiles") if p.name == "infantry"]
    raster = compose_stack(RASTERS / "goteborg.layers", profiles, RouterConfig())[
        "goteborg-infantry"
    ]
    began = time.perf_counter()
    raster.router.preprocess()
    print(f"goteborg-infantry {raster.shape}: landmark tables {time.perf_counter() - began:.1f} s")
    rng = np.random.default_rng(15)
    labels = raster.components(False)
    col, row = (~raster.transform) @ START
    passable = np.argwhere(labels == labels[int(row), int(col)])
    picks = passable[rng.choice(len(passable), size=2 * count * len(OBJECTIVES) + 1)]
    xy = [raster.transform @ (c + 0.5, r + 0.5) for r, c in picks]
    for objective in (None, *OBJECTIVES.values()):  # compile every kernel once
        route(raster, START, xy[-1], objective=objective)
    # Every batch of destinations is fresh (no cached search tree toward any of them).
    plain_all = []
    for n, (name, objective) in enumerate(OBJECTIVES.items()):
        batch = xy[2 * n * count : (2 * n + 1) * count]
        ours = statistics.median(timed(raster, batch, objective))
        fresh = xy[(2 * n + 1) * count : (2 * n + 2) * count]
        plain = statistics.median(timed(raster, fresh, None))
        plain_all.append(plain)
        print(
            f"objective {name:24s}: median {ours:7.1f} ms vs plain route {plain:6.1f} ms "
            f"(cold, {count} queries each): ratio {ours / plain:.1f}"
        )
    ends = locate(raster, START, xy[0], None)
    for name, objective in OBJECTIVES.items():
        options = RouteOptions(objective=objective)
        spent = []
        for _ in range(3):
            raster.derived.clear()  # made afresh: what the first request of it pays
            began = time.perf_counter()
            objective_grid(raster, ends, options, Limits(), None)
            spent.append((time.perf_counter() - began) * 1000)
        steps = stepping(raster, xy[0], objective)
        print(
            f"  {name:24s}: grid made in {statistics.median(spent):6.1f} ms (once per raster "
            f"and objective); a unit stepping toward one destination {steps:5.2f} ms a step"
        )
    print(f"plain route medians: {', '.join(f'{p:.1f}' for p in plain_all)} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
