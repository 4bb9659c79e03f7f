"""Cost-distance raster times on the default raster, beside scikit-image (median of runs).

    PYTHONPATH=. python bench/bench_costdistance.py [--runs 5]

The whole Göteborg raster from one source with corner cutting (the mode in which
``MCP_Geometric.find_costs`` computes the same costs: checked here too), our kernel
against scikit-image on the same float64 slowness array; then our default mode, and a
cost budget (the cropped window the service searches).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from skimage.graph import MCP_Geometric

from service import reach
from service.engine.costdistance import cost_distance
from service.raster.files import load_raster

RASTER = Path(__file__).resolve().parents[1] / "rasters" / "goteborg.tif"
SOURCE_XY = [314575.0, 6405775.0]


def median_s(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        began = time.perf_counter()
        fn()
        times.append(time.perf_counter() - began)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    raster = load_raster(RASTER)
    slowness = raster.slowness
    col, row = raster.fractional_cell(*SOURCE_XY)
    source = (int(row), int(col))
    assert not raster.no_go[source]
    ours, _ = cost_distance(raster.grid, [source], raster.sampling, True)
    theirs, _ = MCP_Geometric(slowness, fully_connected=True, sampling=raster.sampling).find_costs(
        [source]
    )
    finite = np.isfinite(ours)
    assert np.allclose(ours[finite], theirs[finite], rtol=1e-9)
    t_ours = median_s(
        lambda: cost_distance(raster.grid, [source], raster.sampling, True), args.runs
    )
    t_skimage = median_s(
        lambda: MCP_Geometric(slowness, fully_connected=True, sampling=raster.sampling).find_costs(
            [source]
        ),
        args.runs,
    )
    t_default = median_s(lambda: cost_distance(raster.grid, [source], raster.sampling), args.runs)
    t_budget = median_s(
        lambda: reach.cost_distance_tiff(raster, [SOURCE_XY], max_cost_m=5000.0), args.runs
    )
    rows, cols = raster.shape
    print(
        f"goteborg {rows} x {cols}, {int(finite.sum())} cells reached, median of {args.runs} runs"
    )
    print(f"  corner cutting, ours     {1000 * t_ours:8.1f} ms")
    print(f"  corner cutting, skimage  {1000 * t_skimage:8.1f} ms ({t_skimage / t_ours:.1f}x ours)")
    print(f"  default mode, ours       {1000 * t_default:8.1f} ms")
    print(f"  max_cost_m 5000, GeoTIFF {1000 * t_budget:8.1f} ms (cropped window, written)")


if __name__ == "__main__":
    main()
