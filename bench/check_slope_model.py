"""Whether a slope-true cost with heights read at points can be additive: a check of the
model proposed for issue 12's slope distance from exact points.

The model: a straight segment ``p -> q`` costs its planar cost times
``sqrt(1 + (dz / planar length)**2)``, ``dz = z(q) - z(p)``; ``z`` at a point on a move's
segment is linear between its end centres, elsewhere bilinear between the four
surrounding centres. Two things break additivity (stepping T then T = stepping 2T):

1. *join pieces*: a route's first piece ``P -> e`` (and its last, ``e -> Q``) is no move
   segment. A walk stopped at fraction ``t`` of it has walked ``t`` of that straight
   3-D segment (height linear along it); re-planned from there the point gets its
   bilinear height, so the rest of the piece costs another factor;
2. *crossings*: a point on two move segments (a grid corner lies on both diagonals of
   its square; with 16 neighbours knight's segments cross king's ones inside cells)
   gets two different "linear" heights.

Printed: a worked example on a 2 x 2 raster, then on a DEM (``--raster``, default
Göteborg) the relative difference of the rest of a join piece over random splits, and
the difference between the two diagonal heights at the grid corners.

Run: ``PYTHONPATH=. python -m bench.check_slope_model [--raster rasters/goteborg.tif]``.

The service does not use that model, for these two reasons: it costs a piece by its 3-D
arc length over the ground, which is straight along each move and the bilinear surface
elsewhere (:mod:`service.engine.surface`), so a piece's cost splits exactly at any point
of it. This check stays as the record of why.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from bench.http import REPO
from service.raster.files import load_raster, with_elevation


def bilinear(z: np.ndarray, p) -> float:
    """Height at ``p`` (centre coordinates) between the four surrounding centres."""
    rows, cols = z.shape
    r = min(max(p[0], 0.0), rows - 1.0)
    c = min(max(p[1], 0.0), cols - 1.0)
    r0, c0 = min(int(math.floor(r)), rows - 2), min(int(math.floor(c)), cols - 2)
    fr, fc = r - r0, c - c0
    q = z[r0 : r0 + 2, c0 : c0 + 2]
    top = q[0, 0] * (1 - fc) + q[0, 1] * fc
    return float(top * (1 - fr) + (q[1, 0] * (1 - fc) + q[1, 1] * fc) * fr)


def length3(p, q, zp: float, zq: float, sampling) -> float:
    planar = math.hypot((q[0] - p[0]) * sampling[0], (q[1] - p[1]) * sampling[1])
    return math.sqrt(planar * planar + (zq - zp) ** 2)


def split_error(z: np.ndarray, start, end, t: float, sampling) -> float:
    """Relative difference of the rest of join ``start -> end`` after a stop at ``t``:
    re-planned (bilinear height at the stop) over walked (``(1 - t)`` of the piece)."""
    z0, z1 = bilinear(z, start), float(z[end])
    p = (start[0] + t * (end[0] - start[0]), start[1] + t * (end[1] - start[1]))
    walked = (1 - t) * length3(start, end, z0, z1, sampling)
    return length3(p, end, bilinear(z, p), z1, sampling) / walked - 1.0


def worked_example() -> None:
    z = np.array([[0.0, 0.0], [0.0, 10.0]])
    s = (10.0, 10.0)
    print("2 x 2 centres, 10 m cells, heights [[0, 0], [0, 10]] m:")
    print(
        "  grid corner (0.5, 0.5): on diagonal (0,0)-(1,1) 5.0 m, on (0,1)-(1,0) 0.0 m, "
        f"bilinear {bilinear(z, (0.5, 0.5)):.2f} m"
    )
    start, end, t = (0.2, 0.1), (1, 1), 0.5
    p = (0.6, 0.55)
    rest_walked = (1 - t) * length3(start, end, bilinear(z, start), 10.0, s)
    rest_planned = length3(p, end, bilinear(z, p), 10.0, s)
    print(
        f"  join P={start} -> centre {end}, stopped half way at {p}: height along the join "
        f"{(bilinear(z, start) + 10.0) / 2:.3f} m, bilinear {bilinear(z, p):.3f} m; rest "
        f"walked {rest_walked:.4f} m, re-planned {rest_planned:.4f} m "
        f"({rest_planned / rest_walked - 1:+.2%})"
    )


def on_dem(path: Path, samples: int, seed: int) -> None:
    raster = with_elevation(load_raster(path), path)
    if raster.elevation is None:
        raise SystemExit(f"{path} has no elevation")
    z = np.asarray(raster.elevation, dtype=np.float64)
    rows, cols = z.shape
    rng = np.random.default_rng(seed)
    errors: list[float] = []
    while len(errors) < samples:
        a = (int(rng.integers(1, rows - 1)), int(rng.integers(1, cols - 1)))
        start = (a[0] + rng.uniform(-0.5, 0.5), a[1] + rng.uniform(-0.5, 0.5))
        end = (a[0] + int(rng.integers(-1, 2)), a[1] + int(rng.integers(-1, 2)))
        if math.isfinite(bilinear(z, start)) and math.isfinite(z[end]):
            errors.append(abs(split_error(z, start, end, rng.uniform(0.05, 0.95), raster.sampling)))
    e = np.array(errors)
    print(
        f"{path.name} {rows} x {cols}, {raster.res_x:g} m: rest of a join piece after a split, "
        f"|re-planned / walked - 1| over {samples} random splits: median {np.median(e):.1e}, "
        f"90 % {np.quantile(e, 0.9):.1e}, max {e.max():.1e}; over 1e-6: {(e > 1e-6).mean():.1%}"
    )
    twist = np.abs(z[:-1, :-1] + z[1:, 1:] - z[:-1, 1:] - z[1:, :-1]) / 2.0
    twist = twist[np.isfinite(twist)]
    print(
        f"  grid corners: |height on one diagonal - on the other| median {np.median(twist):.3f} "
        f"m, 90 % {np.quantile(twist, 0.9):.3f} m, max {twist.max():.2f} m; over 1 mm: "
        f"{(twist > 1e-3).mean():.1%}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--raster", type=Path, default=REPO / "rasters" / "goteborg.tif")
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    worked_example()
    on_dem(args.raster, args.samples, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
