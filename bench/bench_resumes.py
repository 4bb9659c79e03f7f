"""``python -m bench.bench_resumes``: how often a unit's next time step needs a search.

Units walk toward their destinations on Göteborg in process (``ops.resistance``, as a
single request or a batch item runs it), each step starting where the last one ended;
with ``--drift`` metres the simulator moves each unit a little on its own after every
step (a normal offset in x and y), as one that does its own movement would. For each band
(``COSTRASTERKIT_ROUTE_BAND_CELLS``: how far past its start a search goes on), run in
alternation ``--runs`` times, it prints the steps that needed a resumed search per 100,
the time of the steps read off a tree (p50, p95), of the steps that searched, and the
bytes a saved tree takes. The first step of every unit (a fresh search) is not counted.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from bench.engine import GOTEBORG
from bench.http import units
from service.ops.options import Limits, RouteOptions
from service.ops.resistance import resistance
from service.raster.files import load_raster


def walk(raster, bodies: list[dict], steps: int, drift: float, seed: int) -> dict:
    router = raster.router
    rng = np.random.default_rng(seed)
    bodies = [dict(b) for b in bodies]
    cached, searched = [], []
    before = router.cache.stats()
    for step in range(steps):
        if step == 1:
            before = router.cache.stats()
        for i, body in enumerate(bodies):
            misses = router.cache.misses
            began = time.perf_counter()
            answer = resistance(
                raster,
                body["start"],
                body["destination"],
                RouteOptions(),
                Limits(),
                time_step_s=body["time_step_s"],
                max_speed_mps=body["max_speed_mps"],
            )
            took = time.perf_counter() - began
            if step > 0:
                (searched if router.cache.misses != misses else cached).append(took)
            x, y = answer["position"]
            if drift:
                x, y = x + rng.normal(0.0, drift), y + rng.normal(0.0, drift)
            bodies[i] = {**body, "start": [x, y]}
    after = router.cache.stats()
    counted = len(cached) + len(searched)
    return {
        "resumes_per_100": 100 * (after["resumed"] - before["resumed"]) / counted,
        "cached_us": np.percentile(np.array(cached) * 1e6, [50, 95]) if cached else [0, 0],
        "searched_ms": statistics.median(searched) * 1e3 if searched else 0.0,
        "tree_bytes": after["bytes"] / max(after["entries"], 1),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.bench_resumes", description=__doc__)
    p.add_argument("--units", type=int, default=300)
    p.add_argument("--steps", type=int, default=12)
    p.add_argument("--drift", type=float, default=0.0, help="metres (standard deviation)")
    p.add_argument("--bands", type=float, nargs="+", default=[0.0, 2.0])
    p.add_argument("--runs", type=int, default=2)
    args = p.parse_args(argv)
    raster = load_raster(GOTEBORG)
    router = raster.router
    router.preprocess()
    bodies = units(raster, args.units, seed=1)
    walk(raster, bodies[:20], 3, args.drift, 0)  # compile what the first steps use
    rows: dict[float, list[dict]] = {band: [] for band in args.bands}
    for run in range(args.runs):
        for band in args.bands:
            router.cache.clear()
            router.config = dataclasses.replace(router.config, band_cells=band)
            rows[band].append(walk(raster, bodies, args.steps, args.drift, seed=run))
    print(
        f"{args.units} units x {args.steps} steps on Göteborg, drift {args.drift} m, "
        f"medians of {args.runs} alternating runs"
    )
    for band, runs in rows.items():
        med = {k: statistics.median(float(np.asarray(r[k]).flat[0]) for r in runs) for k in runs[0]}
        p95 = statistics.median(float(r["cached_us"][1]) for r in runs)
        print(
            f"  band {band:g} cells: resumed {med['resumes_per_100']:.2f} per 100 steps, "
            f"cached step p50 {med['cached_us']:.0f} us p95 {p95:.0f} us, "
            f"searching step {med['searched_ms']:.2f} ms, tree {med['tree_bytes'] / 1024:.0f} KiB"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
