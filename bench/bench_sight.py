"""Viewshed kernel and 3-D (slope-true) search against their plain references.

    PYTHONPATH=. python bench/bench_sight.py

Same process, same data, median of several runs; prints times and ratios. Then the
kernels on the Göteborg tile (rasters/goteborg.layers elevation): a 3 km viewshed and
the README's route with and without slope_distance.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from service.engine.grid import grid_from_slowness
from service.engine.route import find_path
from service.engine.slope import find_path_3d, reference_least_cost_3d
from service.engine.viewshed import add_viewshed, reference_visible

REPO = Path(__file__).resolve().parents[1]


def median_s(fn, runs: int = 5) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def viewshed_vs_reference(side: int = 41) -> None:
    rng = np.random.default_rng(7)
    z = rng.uniform(0, 20, (side, side)).astype(np.float32)
    o = (side // 2, side // 2)
    zl = z.tolist()

    def ours():
        add_viewshed(np.zeros(z.shape, bool), z, o, (10.0, 10.0), 2.0, 2.0, 1e9)

    def reference():
        for r in range(side):
            for c in range(side):
                reference_visible(zl, o, (r, c), (10.0, 10.0), 2.0, 2.0, 1e9)

    ours()
    a, b = median_s(ours), median_s(reference, 3)
    print(
        f"viewshed {side}x{side}: kernel {a * 1e3:.2f} ms, reference {b * 1e3:.0f} ms, "
        f"ratio {b / a:.0f}x"
    )


def slope_vs_reference(side: int = 60) -> None:
    rng = np.random.default_rng(8)
    s = 1.0 / (1.0 - rng.integers(0, 60, (side, side)) / 90.0)
    z = rng.uniform(0, 30, (side, side)).astype(np.float32)
    grid = grid_from_slowness(s)
    end = (side - 1, side - 1)

    def ours():
        find_path_3d(grid, z, (0, 0), end, (10.0, 10.0), False)

    def reference():
        reference_least_cost_3d(s, z, (0, 0), end, (10.0, 10.0))

    ours()
    a, b = median_s(ours), median_s(reference, 3)
    print(
        f"3-D search {side}x{side}: kernel {a * 1e3:.2f} ms, reference {b * 1e3:.0f} ms, "
        f"ratio {b / a:.0f}x"
    )


def goteborg() -> None:
    from service.raster.files import load_raster, with_elevation

    path = REPO / "rasters" / "goteborg.tif"
    g = with_elevation(load_raster(path), path)
    view = median_s(
        lambda: add_viewshed(
            np.zeros(g.shape, bool), g.elevation, (700, 1190), g.sampling, 2.0, 2.0, 3000.0
        )
    )
    start, dest = (600, 1150), (800, 1250)
    find_path_3d(g.grid, g.elevation, start, dest, g.sampling, False)
    flat = median_s(lambda: find_path(g.grid, start, dest, g.sampling, False))
    steep = median_s(lambda: find_path_3d(g.grid, g.elevation, start, dest, g.sampling, False))
    print(
        f"goteborg: 3 km viewshed {view * 1e3:.1f} ms; README route: octile A* "
        f"{flat * 1e3:.1f} ms, 3-D A* {steep * 1e3:.1f} ms (ratio {steep / flat:.1f}x)"
    )


if __name__ == "__main__":
    viewshed_vs_reference()
    slope_vs_reference()
    goteborg()
