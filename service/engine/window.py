"""Least-cost paths on rasters read window by window, with a proof of optimality.

The search runs inside a window ``W`` (the endpoints' bounding box plus a margin). A
path that leaves ``W`` must settle, on its way out, a cell on an *open* side of ``W``
(a side that is not the raster's edge). A* settles cells in nondecreasing
``f = g + h`` with a consistent ``h``, so if the start settles before any open-side
cell, every path leaving ``W`` costs at least as much as the one found: it is optimal
in the whole raster. If an open-side cell settles first, the window grows (the margin
doubles) and the search starts again, up to ``max_cells`` cells. If the search runs out
of cells without touching an open side, the destination's region lies inside ``W``
and the start is truly unreachable.

The heuristic is the octile distance times the smallest slowness any cell can have
(``min_slowness``), a bound that holds outside the window as well.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from service.engine import astar
from service.engine.grid import Grid
from service.errors import NoRoute, RequestTooLarge

Window = tuple[int, int, int, int]  # row0, row1, col0, col1 (half-open)


@dataclass(frozen=True)
class WindowedPath:
    """The path in window-local cells, its cost, the window it was proven in, and work done."""

    cells: np.ndarray
    cost: float
    expanded: int
    window: Window
    grid: Grid
    attempts: int
    cells_read: int


def window_around(
    start: tuple[int, int], dest: tuple[int, int], margin: int, shape: tuple[int, int]
) -> Window:
    """The endpoints' bounding box grown by ``margin`` cells, clipped to the raster."""
    rows, cols = shape
    r0 = max(min(start[0], dest[0]) - margin, 0)
    r1 = min(max(start[0], dest[0]) + margin + 1, rows)
    c0 = max(min(start[1], dest[1]) - margin, 0)
    c1 = min(max(start[1], dest[1]) + margin + 1, cols)
    return r0, r1, c0, c1


def windowed_path(
    read: Callable[[Window], Grid],
    shape: tuple[int, int],
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float],
    corner_cutting: bool,
    min_slowness: float,
    first_margin: int = 64,
    max_cells: int = 36_000_000,
) -> WindowedPath:
    """Find the least-cost path reading only windows around the endpoints.

    Parameters
    ----------
    read : callable
        ``read((row0, row1, col0, col1))`` returns the :class:`Grid` of that window.
    shape : (rows, cols)
        The whole raster's shape.
    start, dest : (row, col)
        Passable cells of the whole raster.
    min_slowness : float
        A lower bound of every cell's slowness in the whole raster.
    first_margin, max_cells : int
        The first margin (at least a quarter of the endpoints' distance is used), and
        the largest window tried.

    Raises
    ------
    NoRoute
        If the start is unreachable from the destination.
    RequestTooLarge
        If optimality cannot be proven in a window of ``max_cells`` cells.
    """
    res_y, res_x = float(sampling[0]), float(sampling[1])
    span = max(abs(start[0] - dest[0]), abs(start[1] - dest[1]))
    margin = max(int(first_margin), span // 4, 1)
    attempts = 0
    cells_read = 0
    expanded_total = 0
    while True:
        window = window_around(start, dest, margin, shape)
        r0, r1, c0, c1 = window
        size = (r1 - r0) * (c1 - c0)
        if size > max_cells:
            raise RequestTooLarge(
                f"the least-cost path from cell {tuple(start)} to {tuple(dest)} could not be "
                f"proven optimal within {max_cells} cells around them (the search window "
                "limit, COSTRASTERKIT_WINDOW_MAX_CELLS); choose closer points"
            )
        grid = read(window)
        attempts += 1
        cells_read += size
        cols = c1 - c0
        s_id = (start[0] - r0) * cols + (start[1] - c0)
        d_id = (dest[0] - r0) * cols + (dest[1] - c0)
        open_sides = (r0 > 0, r1 < shape[0], c0 > 0, c1 < shape[1])
        ws = astar.Workspace(size)
        astar.seed_roots(
            ws, np.array([d_id], dtype=np.int64), s_id, cols, res_y, res_x, min_slowness
        )
        status, cost, expanded = astar.run(
            ws,
            grid.codes,
            grid.lut,
            s_id,
            (0, r1 - r0, 0, cols),
            open_sides,
            res_y,
            res_x,
            bool(corner_cutting),
            min_slowness,
        )
        expanded_total += expanded
        if status == astar.FOUND:
            return WindowedPath(
                astar.trace(ws, s_id, cols),
                cost,
                expanded_total,
                window,
                grid,
                attempts,
                cells_read,
            )
        if status == astar.EXHAUSTED:
            raise NoRoute(
                f"no route from cell {tuple(start)} to cell {tuple(dest)}: "
                "they lie in regions separated by NO-GO cells"
            )
        if not any(open_sides):  # pragma: no cover - a whole raster has no open side
            raise AssertionError("a border was reached in a window without open sides")
        margin *= 2
