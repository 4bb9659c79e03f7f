"""Slope-true least-cost routes (``slope_distance``) between cell centres on a DEM-backed
raster: the time per route of the 8- and 16-neighbour engines (``paths.shortest_path``
with elevation), best of 3 per route, median over seeded routes of up to ``--reach``
cells. The figure routes from exact points are to be measured against.

Run: ``PYTHONPATH=. python -m bench.bench_slope_routes [--raster rasters/goteborg.tif]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from bench.http import REPO
from service.engine.paths import Graph, shortest_path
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
    for neighbours in (8, 16):
        graph = Graph(False, neighbours, raster.elevation)
        shortest_path(raster.grid, *pairs[0], raster.sampling, graph)  # compiled, warm
        best, expanded = [], []
        for a, b in pairs:
            times = []
            for _ in range(3):
                began = time.perf_counter()
                found = shortest_path(raster.grid, a, b, raster.sampling, graph)
                times.append(time.perf_counter() - began)
            best.append(min(times))
            expanded.append(found.expanded)
        print(
            f"{neighbours} neighbours, slope_distance, centre to centre, {len(pairs)} routes "
            f"(<= {args.reach} cells each axis) on {args.raster.name} {raster.shape}: median "
            f"{statistics.median(best) * 1e3:.1f} ms (min {min(best) * 1e3:.1f}, max "
            f"{max(best) * 1e3:.1f}), median cells expanded {statistics.median(expanded):.0f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
