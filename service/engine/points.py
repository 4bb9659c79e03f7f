"""Least-cost paths between two *points*: the cell graph plus the exact end pieces.

A start ``P`` lies in cell ``a``, a destination ``Q`` in cell ``b`` (centre
coordinates, :mod:`.segments`). The graph is the 8-neighbour cell-centre graph plus
``P`` and ``Q``: ``P`` joins it by straight segments to the centre of ``a`` and to the
centres of ``a``'s neighbours (its *entries*), or, when it lies on a move's segment, to
that segment's two ends only (:func:`~.segments.entries`); ``Q`` likewise, and ``P``
joins ``Q`` directly when ``b`` is ``a`` or one of its neighbours
(:func:`~.segments.joins_directly`); each segment costs what the cells it crosses make
it (:func:`~.segments.segment_cost`).

The search is the same exact kernel (:mod:`.astar`) rooted at ``Q``'s entries (each at
its segment's cost to ``Q``), run until a virtual node for ``P`` settles: it is reached
from each of ``P``'s entries at that entry's segment cost, and guided by bounds that
stay consistent for a point (:func:`~.astar.point_target`). So the tree it leaves is
rooted at ``Q``: a later start ``P'`` whose entries it all settled is answered from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from service.engine import astar
from service.engine.grid import Grid
from service.engine.segments import cell_of, entries, joins_directly, segment_cost

Point = tuple[float, float]


@dataclass(frozen=True)
class Ends:
    """Both points of a search, their cells, the start's entries (flat ids, costs), and the
    cost of the direct segment (``inf`` when the cells are not neighbours or it is
    blocked). The destination's entries are made by a search only
    (:func:`dest_entries`): a step read off a saved tree needs none."""

    start: Point
    dest: Point
    start_cell: tuple[int, int]
    dest_cell: tuple[int, int]
    start_ids: np.ndarray
    start_cost: np.ndarray
    direct: float


def as_point(p) -> Point:
    return float(p[0]), float(p[1])


def ends_of(grid: Grid, start, dest, sampling, corner_cutting: bool) -> Ends:
    """The :class:`Ends` of a search from ``start`` to ``dest`` (centre coordinates)."""
    codes, lut = grid.codes, grid.lut
    rows, cols = codes.shape
    res_y, res_x = float(sampling[0]), float(sampling[1])
    p, q = as_point(start), as_point(dest)
    a = cell_of(p[0], p[1], rows, cols)
    b = cell_of(q[0], q[1], rows, cols)
    cc = bool(corner_cutting)
    s_ids, s_cost = _entries(p, a, grid, res_y, res_x, cc)
    direct = np.inf
    if joins_directly(p, q, codes.shape):
        direct = segment_cost(p[0], p[1], q[0], q[1], codes, lut, res_y, res_x, cc)
    return Ends(p, q, a, b, s_ids, s_cost, float(direct))


def dest_entries(grid: Grid, ends: Ends, sampling, corner_cutting: bool):
    """``(ids, costs)``: where the destination of ``ends`` joins the graph."""
    res_y, res_x = float(sampling[0]), float(sampling[1])
    return _entries(ends.dest, ends.dest_cell, grid, res_y, res_x, bool(corner_cutting))


def _entries(p: Point, cell, grid: Grid, res_y, res_x, cc) -> tuple[np.ndarray, np.ndarray]:
    if p == (float(cell[0]), float(cell[1])):
        # A point at its cell's centre is that centre: its other entries' segments are
        # the centre's own steps, so they add nothing (and the search is the cell one).
        cols = grid.shape[1]
        if math.isfinite(grid.lut[grid.codes[cell]]):
            return np.array([cell[0] * cols + cell[1]], dtype=np.int64), np.zeros(1)
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    return entries(p[0], p[1], grid.codes, grid.lut, res_y, res_x, cc)


def target_of(ends: Ends, shape, sampling, hscale: float, bounds) -> astar.Target:
    rows, cols = shape
    aim = ends.start_cell[0] * cols + ends.start_cell[1]
    return astar.point_target(
        rows * cols, aim, ends.start_ids, ends.start_cost, sampling, hscale, bounds
    )


def best_entry(ws: astar.Workspace, ends: Ends) -> tuple[int, float]:
    """The entry of the start the search reached most cheaply: ``(id, total cost)``."""
    total = ws.g[ends.start_ids] + ends.start_cost
    total[~astar.settled(ws, ends.start_ids)] = np.inf
    i = int(np.argmin(total)) if total.size else -1
    return (int(ends.start_ids[i]), float(total[i])) if i >= 0 else (-1, np.inf)


def polyline(ends: Ends, chain_ids: np.ndarray, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """``(points, cells)``: the path ``[P, centres of the chain, Q]`` without repeated
    points, and the cells of its vertices (``a``, the chain, ``b``) without repeats."""
    n = chain_ids.size
    cells = np.empty((n + 2, 2), dtype=np.int64)
    cells[0] = ends.start_cell
    cells[1 : n + 1, 0] = chain_ids // cols
    cells[1 : n + 1, 1] = chain_ids % cols
    cells[n + 1] = ends.dest_cell
    pts = cells.astype(np.float64)
    pts[0] = ends.start
    pts[n + 1] = ends.dest
    keep = np.ones(n + 2, dtype=bool)
    keep[1:] = (pts[1:] != pts[:-1]).any(axis=1)
    ckeep = np.ones(n + 2, dtype=bool)
    ckeep[1:] = (cells[1:] != cells[:-1]).any(axis=1)
    return pts[keep], cells[ckeep]


def run_search(
    grid: Grid,
    ws: astar.Workspace,
    ends: Ends,
    sampling,
    corner_cutting: bool,
    hscale: float,
    bounds: tuple = astar.NO_BOUNDS,
    tree=None,
    budget: int = 0,
    window=None,
    open_sides=(False, False, False, False),
) -> tuple[int, float, int]:
    """Search from ``Q``'s entries (or resume ``tree``) until ``P``'s node settles:
    ``(status, cost, cells expanded)`` as :func:`~.astar.run`."""
    rows, cols = grid.shape
    res_y, res_x = float(sampling[0]), float(sampling[1])
    target = target_of(ends, grid.shape, sampling, hscale, bounds)
    if tree is not None:
        astar.resume(ws, tree.ids, tree.g, tree.flag, target, cols, res_y, res_x, hscale, bounds)
    else:
        d_ids, d_cost = dest_entries(grid, ends, sampling, corner_cutting)
        astar.seed_roots(ws, d_ids, target, cols, res_y, res_x, hscale, bounds, g0=d_cost)
    return astar.run(
        ws,
        grid.codes,
        grid.lut,
        target,
        window or (0, rows, 0, cols),
        open_sides,
        res_y,
        res_x,
        bool(corner_cutting),
        hscale,
        bounds,
        budget,
    )


def settle_band(
    grid: Grid,
    ws: astar.Workspace,
    ends: Ends,
    sampling,
    corner_cutting: bool,
    hscale: float,
    bounds: tuple,
    stop_key: float,
    stop_after: int = 0,
) -> tuple[float, int]:
    """Go on with a search that settled ``P`` (:func:`run_search`), with the same
    heuristic, until the queue's least key passes ``stop_key`` (or ``stop_after`` cells
    more were expanded): ``(frontier, cells expanded)``, ``frontier`` the least key left
    in the queue (``inf`` when it ran dry). The cells it settles have their exact costs
    as any settled cell does, so later starts near the path are read off the tree.
    """
    rows, cols = grid.shape
    target = target_of(ends, grid.shape, sampling, hscale, bounds)
    # The same bounds, no target to settle: only the stop key ends it.
    band = replace(target, node=-1, ent_ids=target.ent_ids[:0], ent_cost=target.ent_cost[:0])
    status, frontier, expanded = astar.run(
        ws,
        grid.codes,
        grid.lut,
        band,
        (0, rows, 0, cols),
        (False, False, False, False),
        float(sampling[0]),
        float(sampling[1]),
        bool(corner_cutting),
        hscale,
        bounds,
        0,
        stop_key,
        stop_after,
    )
    return (frontier if status == astar.STOPPED else np.inf), expanded
