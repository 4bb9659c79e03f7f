"""Slope-true least-cost routes (``slope_distance``) on a DEM-backed raster: the time per
route of the engines side by side in one process, best of 3 per route, median over seeded
routes of up to ``--reach`` cells:

* *cells* (the engines before routes ran from exact points): ``slope.find_path_3d`` (8
  neighbours, heapq of tuples, full-raster arrays) and ``knight.find_path16`` with
  elevation (16), centre to centre;
* *points*: ``slope_points.find_path_slope_points`` (the 16-neighbour kernel, king's moves
  alone for 8), centre to centre (the same costs, checked here) and between exact points
  off the centres (joins over the bilinear ground).

Run: ``PYTHONPATH=. python -m bench.bench_slope_routes [--raster rasters/goteborg.tif]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from bench.http import REPO
from service.engine.knight import find_path16
from service.engine.slope import find_path_3d
from service.engine.slope_points import find_path_slope_points
from service.raster.files import load_raster, with_elevation


def pairs_on(raster, count: int, reach: int, seed: int) -> list[tuple]:
    labels = raster.components(False)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == sizes.argmax())
    rng = np.random.default_rng(seed)
    rows, cols = labels.shape
    out: list[tuple] = []
    while len(out) < count:
        a = cells[rng.integers(len(cells))]
        b = a + rng.integers(-reach, reach + 1, size=2)
        if 0 <= b[0] < rows and 0 <= b[1] < cols and labels[tuple(b)] == labels[tuple(a)]:
            out.append((tuple(map(float, a)), tuple(map(float, b))))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--raster", type=Path, default=REPO / "rasters" / "goteborg.tif")
    parser.add_argument("--routes", type=int, default=6)
    parser.add_argument("--reach", type=int, default=60, help="cells, each axis")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args(argv)
    raster = with_elevation(load_raster(args.raster), args.raster)
    if raster.elevation is None:
        raise SystemExit(f"{args.raster} has no elevation")
    pairs = pairs_on(raster, args.routes, args.reach, args.seed)
    rng = np.random.default_rng(args.seed)
    off = [
        tuple((np.array(x) + rng.uniform(-0.45, 0.45, 2)).tolist()) for pair in pairs for x in pair
    ]
    points = list(zip(off[::2], off[1::2]))
    grid, z, sampling = raster.grid, raster.elevation, raster.sampling

    def cells(n):
        def run(a, b):
            ia, ib = tuple(map(int, a)), tuple(map(int, b))
            if n == 8:
                return find_path_3d(grid, z, ia, ib, sampling, False)
            return find_path16(grid, ia, ib, sampling, False, z)

        return run

    def exact(n):
        return lambda a, b: find_path_slope_points(grid, z, a, b, sampling, False, n)

    for neighbours in (8, 16):
        medians = {}
        for label, run, ends in (
            ("cells", cells(neighbours), pairs),
            ("points, centre to centre", exact(neighbours), pairs),
            ("points, off the centres", exact(neighbours), points),
        ):
            run(*ends[0])  # compiled, warm
            best, expanded, costs = [], [], []
            for a, b in ends:
                times = []
                for _ in range(3):
                    began = time.perf_counter()
                    found = run(a, b)
                    times.append(time.perf_counter() - began)
                best.append(min(times))
                expanded.append(found.expanded)
                costs.append(found.cost)
            medians[label] = statistics.median(best)
            if label == "cells":
                before = costs
            elif label.endswith("centre to centre"):
                worst = max(abs(c / b - 1) for c, b in zip(costs, before))
                label += f" (cost vs cells: max rel. diff {worst:.1e})"
            print(
                f"{neighbours} neighbours, slope_distance, {label}, {len(ends)} routes "
                f"(<= {args.reach} cells each axis) on {args.raster.name} {raster.shape}: median "
                f"{statistics.median(best) * 1e3:.2f} ms (min {min(best) * 1e3:.2f}, max "
                f"{max(best) * 1e3:.2f}), median cells expanded {statistics.median(expanded):.0f}"
            )
        ratio = medians["cells"] / medians["points, centre to centre"]
        print(
            f"  {neighbours} neighbours: cells / points (centre to centre) median ratio {ratio:.1f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
