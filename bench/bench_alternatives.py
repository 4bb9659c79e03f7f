"""Alternative routes on the default raster (median of several runs), beside one search.

    PYTHONPATH=. python bench/bench_alternatives.py [--runs 5]

For the README's route (~11 km) and k = 2, 3, 5: the time of ``alternative_paths`` given
the optimum (what the endpoint does), against one fresh A* search for the optimum on the
same grid in the same process, with the ratio; and how many routes came back.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.bench_pictures import median_ms
from service.engine.alternatives import alternative_paths
from service.engine.paths import Graph
from service.engine.route import find_path
from service.raster.coords import point_to_cell
from service.raster.files import load_raster

RASTER = Path(__file__).resolve().parents[1] / "rasters" / "goteborg.tif"
START, DESTINATION = [314575.0, 6405775.0], [319575.0, 6395775.0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs
    raster = load_raster(RASTER)
    start = point_to_cell(raster, START, None, "start")
    dest = point_to_cell(raster, DESTINATION, None, "destination")
    grid, sampling = raster.grid, raster.sampling
    best = find_path(grid, start, dest, sampling, False)
    one = median_ms(runs, find_path, grid, start, dest, sampling, False)
    print(f"raster {raster.name} {raster.shape}, route {len(best.cells)} cells")
    print(f"one A* search for the optimum: {one:8.1f} ms")
    for k in (2, 3, 5):
        found = alternative_paths(
            grid, start, dest, sampling, Graph(), k, optimum=(best.cells, best.cost)
        )
        ms = median_ms(
            runs,
            alternative_paths,
            grid,
            start,
            dest,
            sampling,
            Graph(),
            k,
            optimum=(best.cells, best.cost),
        )
        worst = max(r.cost for r in found.routes) / best.cost
        print(
            f"k={k}: {ms:8.1f} ms = {ms / one:5.1f}x one search; {len(found.routes)} routes "
            f"in {found.searches} searches, dearest {worst:.3f}x the optimum"
        )


if __name__ == "__main__":
    main()
