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

from service.engine import astar, points
from service.engine.grid import Grid
from service.engine.segments import cell_of
from service.errors import NoRoute, RequestTooLarge

Window = tuple[int, int, int, int]  # row0, row1, col0, col1 (half-open)


@dataclass(frozen=True)
class WindowedPath:
    """The path in window-local cells (and ``points``, the window-local polyline from the
    exact start to the exact destination), its cost, the window it was proven in, and
    work done."""

    cells: np.ndarray
    cost: float
    expanded: int
    window: Window
    grid: Grid
    attempts: int
    cells_read: int
    points: np.ndarray | None = None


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
    start: tuple[float, float],
    dest: tuple[float, float],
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
        Points in passable cells of the whole raster, in centre coordinates
        (:mod:`.segments`), or cells (their centres).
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
    p, q = points.as_point(start), points.as_point(dest)
    ra, ca = cell_of(p[0], p[1], shape[0], shape[1])
    rb, cb = cell_of(q[0], q[1], shape[0], shape[1])
    start, dest = (int(ra), int(ca)), (int(rb), int(cb))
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
        open_sides = (r0 > 0, r1 < shape[0], c0 > 0, c1 < shape[1])
        ws = astar.Workspace(size)
        ends = points.ends_of(
            grid, (p[0] - r0, p[1] - c0), (q[0] - r0, q[1] - c0), sampling, corner_cutting
        )
        status, cost, expanded = points.run_search(
            grid,
            ws,
            ends,
            sampling,
            corner_cutting,
            min_slowness,
            window=(0, r1 - r0, 0, cols),
            open_sides=open_sides,
        )
        expanded_total += expanded
        if status == astar.FOUND or (status == astar.EXHAUSTED and np.isfinite(ends.direct)):
            chain = np.zeros(0, dtype=np.int64)
            if status == astar.FOUND:
                entry, cost = points.best_entry(ws, ends)
                chain = astar.trace_ids(ws, entry, cols)
            else:
                cost = np.inf
            if ends.direct <= cost:
                cost, chain = ends.direct, np.zeros(0, dtype=np.int64)
            pts, cells = points.polyline(ends, chain, cols)
            return WindowedPath(
                cells, float(cost), expanded_total, window, grid, attempts, cells_read, pts
            )
        if status == astar.EXHAUSTED:
            raise NoRoute(
                f"no route from cell {tuple(start)} to cell {tuple(dest)}: "
                "they lie in regions separated by NO-GO cells"
            )
        if not any(open_sides):  # pragma: no cover - a whole raster has no open side
            raise AssertionError("a border was reached in a window without open sides")
        margin *= 2
