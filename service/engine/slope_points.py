"""Slope-true least-cost routes between two *points* (8 or 16 neighbours).

The graph is that of :mod:`.points` and :func:`~.knight.find_path16_points`: the cell
centres joined by moves, plus the start ``P`` and the destination ``Q``, each joined to
its cell's centre and that cell's neighbours' centres (a point on a move's segment: to
that segment's ends), the two directly when their cells are neighbours. Lengths are 3-D
over the ground of :mod:`.surface`:

* a centre-to-centre move is ``sqrt(s**2 + dz**2)`` long and costs that times the mean
  slowness of the cells it crosses (two for a king's move, four for a knight's), an
  unknown height counting it level: the same moves as :mod:`.slope` and
  :func:`~.knight.find_path16` with elevation;
* a join on a move's segment, from ``X`` at fraction ``t`` of ``A -> B`` to ``B``, is that
  fraction of the move: its planar cost cut by cells as on the planar graph, times the
  move's own ``sqrt(1 + (dz_AB / s_AB)**2)`` (more generally, any stretch of a piece that
  lies on a move's segment runs on that move's straight ground, :mod:`.surface`); a point
  on two segments joins each one's ends at that segment's own fraction;
* every other piece (a join from another point, the direct ``P -> Q``) runs over the
  bilinear surface through the centres' heights, costed by slowness times its 3-D arc
  length cell by cell (:func:`~.surface.piece_cost`).

So a route's cost is additive at every point of its polyline ``P -> centres -> Q``: a
unit walked part-way (:mod:`.slope_walk`) and re-planned from the point reached finds
the rest of the same route at the rest of its cost. The search is the 16-neighbour
kernel (:func:`~.knight.astar_moves`, with the king's moves only for 8 neighbours);
:mod:`.reference_slope` is the plain check.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from service.engine.astar import NO_BOUNDS, Workspace
from service.engine.grid import Grid
from service.engine.knight import DC, DR, astar_moves, search_arrays
from service.engine.potentials import move_bounds
from service.engine.route import PathResult
from service.engine.segments import cell_of, joins_directly, segment_cost, segment_ends
from service.engine.surface import piece_cost, piece_length
from service.errors import NoRoute

KING_DR, KING_DC = DR[:8].copy(), DC[:8].copy()


def moves_of(neighbours: int) -> tuple[np.ndarray, np.ndarray]:
    """The move set ``(dr, dc)`` of 8 or 16 neighbours."""
    return (KING_DR, KING_DC) if neighbours == 8 else (DR, DC)


@numba.njit(cache=True, nogil=True)
def slope_cost(pr, pc, qr, qc, codes, lut, elev, res_y, res_x, cc, dr, dc):  # pragma: no cover
    """The slope-true cost of the straight piece ``p -> q`` (``inf`` if it is blocked)."""
    if segment_cost(pr, pc, qr, qc, codes, lut, res_y, res_x, cc) == np.inf:
        return np.inf
    return piece_cost(pr, pc, qr, qc, codes, lut, elev, res_y, res_x, dr, dc)


@numba.njit(cache=True, nogil=True)
def slope_entries(pr, pc, codes, lut, elev, res_y, res_x, cc, dr, dc):  # pragma: no cover
    """Where a point joins the graph (flat ids, slope-true costs; blocked joins left out):
    the ends of the move segments it lies on when it can reach them all, else its cell's
    centre and that cell's neighbours' (the rule of :func:`~.segments.entries`)."""
    rows, cols = codes.shape
    on_r, on_c = segment_ends(pr, pc, rows, cols, dr, dc)
    ids, costs = _costed(pr, pc, on_r, on_c, codes, lut, elev, res_y, res_x, cc, dr, dc)
    if on_r.size and ids.size == on_r.size:
        return ids, costs
    ar, ac = cell_of(pr, pc, rows, cols)
    er = np.empty(dr.size + 1, dtype=np.int64)
    ec = np.empty(dr.size + 1, dtype=np.int64)
    n = 0
    for k in range(dr.size + 1):
        r = ar if k == dr.size else ar + dr[k]
        c = ac if k == dr.size else ac + dc[k]
        if 0 <= r < rows and 0 <= c < cols:
            er[n] = r
            ec[n] = c
            n += 1
    return _costed(pr, pc, er[:n], ec[:n], codes, lut, elev, res_y, res_x, cc, dr, dc)


@numba.njit(cache=True, nogil=True)
def _costed(pr, pc, er, ec, codes, lut, elev, res_y, res_x, cc, dr, dc):  # pragma: no cover
    cols = codes.shape[1]
    ids = np.empty(er.size, dtype=np.int64)
    costs = np.empty(er.size, dtype=np.float64)
    n = 0
    for k in range(er.size):
        c = slope_cost(
            pr, pc, float(er[k]), float(ec[k]), codes, lut, elev, res_y, res_x, cc, dr, dc
        )
        if c < np.inf:
            ids[n] = er[k] * cols + ec[k]
            costs[n] = c
            n += 1
    return ids[:n], costs[:n]


def _ends(point, cell, grid: Grid, elev, res_y, res_x, cc, dr, dc):
    if point == (float(cell[0]), float(cell[1])):
        cols = grid.shape[1]
        return np.array([cell[0] * cols + cell[1]], dtype=np.int64), np.zeros(1)
    return slope_entries(point[0], point[1], grid.codes, grid.lut, elev, res_y, res_x, cc, dr, dc)


def find_path_slope_points(
    grid: Grid,
    elevation: np.ndarray,
    start,
    dest,
    sampling: tuple[float, float],
    corner_cutting: bool,
    neighbours: int = 8,
    bounds: tuple = NO_BOUNDS,
    workspace: Workspace | None = None,
) -> PathResult:
    """The slope-true least-cost path between two points (centre coordinates).

    Parameters
    ----------
    grid : Grid
        Codes and slowness table (``inf`` = NO-GO).
    elevation : 2-D float array
        Ground height per cell centre (m) on the grid's shape; NaN where unknown.
    start, dest : (row, col) floats
    sampling : (res_y, res_x)
    corner_cutting : bool
    neighbours : 8 or 16
    bounds : (tables, row_of), optional
        The planar 8-neighbour landmark tables of ``grid`` (or of a grid nowhere dearer):
        a slope-true move is never cheaper than its planar one, so they bound it too
        (:func:`~.potentials.move_bounds`).
    workspace : Workspace, optional
        Scratch arrays to search in (:func:`~.knight.search_arrays`).

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or the destination cannot be reached.
    ValueError
        If ``elevation`` is not on the grid's shape.
    """
    if elevation.shape != grid.shape:
        raise ValueError(f"elevation shape {elevation.shape} is not the grid's {grid.shape}")
    rows, cols = grid.shape
    res_y, res_x = float(sampling[0]), float(sampling[1])
    cc = bool(corner_cutting)
    dr, dc = moves_of(neighbours)
    p, q = (float(start[0]), float(start[1])), (float(dest[0]), float(dest[1]))
    a = cell_of(p[0], p[1], rows, cols)
    b = cell_of(q[0], q[1], rows, cols)
    if np.isinf(grid.lut[grid.codes[a]]) or np.isinf(grid.lut[grid.codes[b]]):
        raise NoRoute(f"no route from cell {a} to cell {b}: an endpoint is NO-GO")
    s_ids, s_cost = _ends(p, a, grid, elevation, res_y, res_x, cc, dr, dc)
    d_ids, d_cost = _ends(q, b, grid, elevation, res_y, res_x, cc, dr, dc)
    hscale = grid.min_slowness
    aim = b[0] * cols + b[1]
    cost, expanded, ids = astar_moves(
        grid.codes,
        grid.lut,
        elevation,
        s_ids,
        s_cost,
        d_ids,
        d_cost,
        aim,
        # (a destination off its cell's centre is up to half a cell diagonal from it)
        0.0 if q == (float(b[0]), float(b[1])) else hscale * math.hypot(res_y, res_x) / 2.0,
        res_y,
        res_x,
        cc,
        hscale,
        int(dr.size),
        *move_bounds(bounds, aim, d_ids, d_cost, sampling, int(dr.size), s_ids),
        *search_arrays(workspace, rows * cols),
    )
    if joins_directly(p, q, grid.shape, dr, dc):
        direct = slope_cost(
            p[0], p[1], q[0], q[1], grid.codes, grid.lut, elevation, res_y, res_x, cc, dr, dc
        )
        if direct <= cost:
            cost, ids = direct, np.zeros(0, dtype=np.int64)
    if not np.isfinite(cost):
        raise NoRoute(f"no route from cell {a} to cell {b}: it is closed off by NO-GO")
    chain = np.column_stack((ids // cols, ids % cols)).astype(np.int64)
    pts = np.vstack(([p], chain.astype(np.float64), [q]))
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = (np.diff(pts, axis=0) != 0).any(axis=1)
    cells = np.vstack(([a], chain, [b])).astype(np.int64)
    ckeep = np.ones(len(cells), dtype=bool)
    ckeep[1:] = (np.diff(cells, axis=0) != 0).any(axis=1)
    return PathResult(cells[ckeep], float(cost), int(expanded), pts[keep], ids)


def slope_polyline_cost(
    points, codes, lut, elevation, sampling, corner_cutting: bool, neighbours: int = 8
) -> float:
    """Summed slope-true costs of a polyline's pieces (``inf`` if one is blocked)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    dr, dc = moves_of(neighbours)
    return float(
        _polyline(
            pts,
            codes,
            lut,
            elevation,
            float(sampling[0]),
            float(sampling[1]),
            bool(corner_cutting),
            dr,
            dc,
            True,
        )
    )


def slope_polyline_length(points, elevation, sampling, neighbours: int = 8) -> float:
    """3-D length of a polyline over the ground (:mod:`.surface`)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    dr, dc = moves_of(neighbours)
    codes = np.zeros((1, 1), dtype=np.uint8)
    lut = np.ones(1)
    res_y, res_x = float(sampling[0]), float(sampling[1])
    return float(_polyline(pts, codes, lut, elevation, res_y, res_x, True, dr, dc, False))


@numba.njit(cache=True, nogil=True)
def _polyline(pts, codes, lut, elev, res_y, res_x, cc, dr, dc, costed):  # pragma: no cover
    total = 0.0
    for k in range(pts.shape[0] - 1):
        pr, pc, qr, qc = pts[k, 0], pts[k, 1], pts[k + 1, 0], pts[k + 1, 1]
        if costed:
            total += slope_cost(pr, pc, qr, qc, codes, lut, elev, res_y, res_x, cc, dr, dc)
        else:
            total += piece_length(pr, pc, qr, qc, elev, res_y, res_x, dr, dc)
    return total
