"""A plain per-pixel version of :func:`service.render.frame.sample_shades`, for the tests.

Pixel ``j`` along an axis has edges ``e_j, e_(j+1)`` in fractional cell units. It lies
inside the raster when its centre does. Scaled down (a pixel spans a cell or more), it
covers the cells from ``floor(e_j)`` up to the next pixel's first cell (the last pixel:
up to ``ceil(e_(j+1))``), clipped to the raster and never none; scaled up, the one cell
under its centre. It shows the worst of them: NO-GO if any is, else the largest value.
"""

from __future__ import annotations

import math

import numpy as np

from service.raster.memory import CostRaster
from service.render.frame import Frame
from service.render.ramp import OUTSIDE_INDEX, shade_of


def _ranges(lo: float, hi: float, pixels: int, cells: int) -> list[range | None]:
    step = (hi - lo) / pixels
    edges = [lo + (hi - lo) * j / pixels for j in range(pixels + 1)]
    inside = [0 <= (edges[j] + edges[j + 1]) / 2 < cells for j in range(pixels)]

    def first(j: int) -> int:
        at = edges[j] if step >= 1 else (edges[j] + edges[j + 1]) / 2
        return min(max(math.floor(at), 0), cells - 1)

    last = max((j for j in range(pixels) if inside[j]), default=-1)
    out: list[range | None] = []
    for j in range(pixels):
        if not inside[j]:
            out.append(None)
            continue
        begin = first(j)
        if j < last:
            end = max(begin + 1, first(j + 1))
        elif step >= 1:
            end = max(begin + 1, min(cells, math.ceil(edges[j + 1])))
        else:
            end = begin + 1
        out.append(range(begin, end))
    return out


def reference_shades(raster: CostRaster, frame: Frame) -> np.ndarray:
    """``(height, width)`` shade indices, one pixel at a time."""
    minx, miny, maxx, maxy = frame.bbox
    col_lo, row_lo = raster.fractional_cell(minx, maxy)
    col_hi, row_hi = raster.fractional_cell(maxx, miny)
    rows, cols = raster.shape
    xs = _ranges(col_lo, col_hi, frame.width, cols)
    ys = _ranges(row_lo, row_hi, frame.height, rows)
    out = np.full((frame.height, frame.width), OUTSIDE_INDEX, dtype=np.uint8)
    worst = np.zeros(out.shape, dtype=raster.values.dtype)
    any_no_go = np.zeros(out.shape, dtype=bool)
    for i, row_range in enumerate(ys):
        for j, col_range in enumerate(xs):
            if row_range is None or col_range is None:
                continue
            block = (slice(row_range.start, row_range.stop), slice(col_range.start, col_range.stop))
            worst[i, j] = raster.values[block].max()
            any_no_go[i, j] = raster.no_go[block].any()
    inside = (
        np.array([r is not None for r in ys])[:, None]
        & np.array([c is not None for c in xs])[None, :]
    )
    out[inside] = shade_of(worst[inside], any_no_go[inside], raster.max_cost)
    return out
