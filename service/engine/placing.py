"""Placing a map point on a north-up grid, compiled: the cell holding it and its centre
coordinates (:mod:`.segments`), with the floor rule and the outer-edge tolerance of
``service.raster.coords``, in one call for the common case (the raster's own CRS)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _edge_floor(value, size, tolerance):  # pragma: no cover - compiled
    """``coords._floor_on_edge``, with -1 for any value outside (floored only inside)."""
    if not np.isfinite(value):
        return -1
    if -tolerance <= value < 0:
        return 0
    if size <= value <= size + tolerance:
        return size - 1
    if value < 0 or value >= size:
        return -1
    return int(np.floor(value))


@numba.njit(cache=True, nogil=True)
def own_crs_position(x, y, a, c, e, f, rows, cols):  # pragma: no cover - compiled
    """``(row, col, row point, col point)`` of the map point ``(x, y)`` on the north-up
    grid ``x = a * col + c``, ``y = e * row + f`` (``row`` -1: outside or not finite),
    as ``service.raster.coords.point_position_reference`` computes them (its
    reference, held equal in ``tests/raster/test_coords_fast.py``)."""
    col_f = (x - c) / a
    row_f = (y - f) / e
    tol_x = 0.0
    if np.isfinite(x):
        tol_x = 16 * np.spacing(max(abs(x), 1.0)) / abs(a) + 1e-9
    tol_y = 0.0
    if np.isfinite(y):
        tol_y = 16 * np.spacing(max(abs(y), 1.0)) / abs(e) + 1e-9
    col = _edge_floor(col_f, cols, tol_x)
    row = _edge_floor(row_f, rows, tol_y)
    if row < 0 or col < 0:
        return -1, -1, 0.0, 0.0
    pr = min(max(row_f - 0.5, row - 0.5), np.nextafter(row + 0.5, -np.inf))
    pc = min(max(col_f - 0.5, col - 0.5), np.nextafter(col + 0.5, -np.inf))
    return row, col, pr, pc
