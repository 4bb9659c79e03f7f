"""How much longer than the straight line 8- and 16-neighbour routes are on uniform ground.

    PYTHONPATH=. python bench/bench_elongation.py [--directions 2000] [--radius 150]

On a uniform raster (slowness 1, square cells) a route's cost is its length. For many
random directions the destination is the cell ``radius`` cells from the centre in that
direction; elongation = least cost / Euclidean distance between the cell centres. Prints
max and mean for 8 and 16 neighbours (the same destinations for both), and the search
times (median) beside each other.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from service.engine.grid import grid_from_slowness
from service.engine.knight import find_path16
from service.engine.route import find_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--directions", type=int, default=2000)
    parser.add_argument("--radius", type=float, default=150.0, help="in cells")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    side = int(2 * args.radius) + 3
    grid = grid_from_slowness(np.ones((side, side)))
    centre = (side // 2, side // 2)
    rng = np.random.default_rng(args.seed)
    ratios = {8: [], 16: []}
    seconds = {8: [], 16: []}
    for angle in rng.uniform(0.0, 2 * math.pi, args.directions):
        dest = (
            centre[0] + round(args.radius * math.sin(angle)),
            centre[1] + round(args.radius * math.cos(angle)),
        )
        straight = math.hypot(dest[0] - centre[0], dest[1] - centre[1])
        for neighbours, search in ((8, find_path), (16, find_path16)):
            began = time.perf_counter()
            found = search(grid, centre, dest, (1.0, 1.0), False)
            seconds[neighbours].append(time.perf_counter() - began)
            ratios[neighbours].append(found.cost / straight)
    print(
        f"uniform {side} x {side} raster, {args.directions} random directions, "
        f"radius {args.radius:g} cells"
    )
    for n in (8, 16):
        r = np.array(ratios[n])
        print(
            f"  {n:2d} neighbours: elongation max {r.max():.4f} (+{100 * (r.max() - 1):.2f} %)"
            f", mean {r.mean():.4f} (+{100 * (r.mean() - 1):.2f} %); search median "
            f"{1000 * statistics.median(seconds[n]):.2f} ms"
        )
    ratio = statistics.median(seconds[16]) / statistics.median(seconds[8])
    print(f"  16 / 8 search time: {ratio:.2f}x")


if __name__ == "__main__":
    main()
