"""Grids for objectives: slowness times a per-cell multiplier, and per-term value grids.

An objective (:mod:`service.ops.objective`) minimises ``time * T + sum_k w_k * V_k`` where
``T`` is travel time and ``V_k`` the time-integral of a per-cell value ``v_k`` (seen or
not, a layer) along the route. Every step's cost is linear in the slowness of the cells
it crosses, so that sum is the plain search on the slowness ``s * m`` with the multiplier
``m = time + sum_k w_k * v_k`` per cell, and each term is the path's cost on the slowness
``s * v_k``. NO-GO stays ``inf``.

The multiplied grid keeps the compact code table when ``m`` takes two values (a 0/1
mask: the concealed route's case) and otherwise gives each cell its own table entry
(identity codes, 12 bytes a cell).
"""

from __future__ import annotations

import math

import numpy as np

from service.engine.grid import Grid, code_dtype


def scaled_grid(grid: Grid, factor: float) -> Grid:
    """``slowness * factor`` (``factor > 0``), on the same codes."""
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError("factor must be finite and > 0")
    return Grid(grid.codes, grid.lut * factor)


def masked_grid(grid: Grid, mask: np.ndarray, off: float, on: float) -> Grid:
    """``slowness * (on if mask else off)``, both ``> 0``: codes shifted past the table
    where ``mask`` holds, whose second half holds the slownesses times ``on``.

    Raises
    ------
    ValueError
        If a factor is not finite and positive, or the shapes differ.
    """
    if not all(math.isfinite(f) and f > 0 for f in (off, on)):
        raise ValueError("factors must be finite and > 0")
    if mask.shape != grid.codes.shape:
        raise ValueError("mask must have the grid's shape")
    levels = grid.lut.size
    dtype = code_dtype(2 * levels)
    shifted = grid.codes.astype(dtype) + mask.astype(dtype) * dtype.type(levels)
    return Grid(shifted, np.concatenate((grid.lut * off, grid.lut * on)))


def identity_codes(shape: tuple[int, int]) -> np.ndarray:
    """Codes ``0..rows*cols - 1`` in row-major order: each cell its own table entry."""
    n = int(shape[0]) * int(shape[1])
    return np.arange(n, dtype=code_dtype(n)).reshape(shape)


def multiplied_grid(grid: Grid, multiplier: np.ndarray) -> Grid:
    """``slowness * multiplier`` per cell (``inf`` on NO-GO), one table entry a cell.

    ``multiplier`` must be ``> 0`` and finite on every passable cell a search may reach;
    where it is not, the cell is made NO-GO (the caller has refused objectives where that
    would touch a cell the route could use).

    Raises
    ------
    ValueError
        If the shapes differ.
    """
    if multiplier.shape != grid.codes.shape:
        raise ValueError("multiplier must have the grid's shape")
    slowness = grid.lut[grid.codes]
    ok = np.isfinite(slowness) & np.isfinite(multiplier) & (multiplier > 0)
    lut = np.where(ok, np.where(ok, slowness, 0.0) * np.where(ok, multiplier, 1.0), np.inf)
    lut = lut.ravel()
    return Grid(identity_codes(grid.shape), lut)


def valued_grid(grid: Grid, values: np.ndarray | None, window: tuple[int, int, int, int]) -> Grid:
    """``slowness * values`` over ``window`` (``(row0, row1, col0, col1)``; ``values``
    holds the window's cells, ``None`` is all ones; ``inf`` on NO-GO), to measure one
    term of a path lying inside it."""
    r0, r1, c0, c1 = window
    slowness = grid.lut[grid.codes[r0:r1, c0:c1]]
    if values is None:
        return Grid(identity_codes(slowness.shape), slowness.ravel())
    part = np.asarray(values, dtype=np.float64)
    if part.shape != slowness.shape:
        raise ValueError("values must have the window's shape")
    finite = np.isfinite(slowness)
    lut = np.where(finite, np.where(finite, slowness, 0.0) * part, np.inf).ravel()
    return Grid(identity_codes(slowness.shape), lut)


def path_window(points: np.ndarray, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """The cells around a path (cells or centre-coordinate points), one cell of margin
    (a segment near a corner is checked against the cells beside it)."""
    pts = np.asarray(points, dtype=np.float64)
    rows, cols = shape
    r0 = max(int(math.floor(pts[:, 0].min() + 0.5)) - 2, 0)
    c0 = max(int(math.floor(pts[:, 1].min() + 0.5)) - 2, 0)
    r1 = min(int(math.floor(pts[:, 0].max() + 0.5)) + 3, rows)
    c1 = min(int(math.floor(pts[:, 1].max() + 0.5)) + 3, cols)
    return r0, r1, c0, c1
