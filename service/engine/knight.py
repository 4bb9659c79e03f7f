"""16-neighbour routing: the 8 king's moves plus the 8 knight's moves ``(±1, ±2), (±2, ±1)``.

An 8-connected path overstates a straight distance by up to ~8 %; knight's moves bring
that to ~3 %. A knight's move from ``a`` to ``b`` crosses two more cells ``c1, c2``
(the cell beside ``a`` and the one beside ``b`` along its long axis): its segment runs
exactly a quarter of its length in each of ``a, c1, c2, b``, so it costs
``s * (slowness_a + slowness_c1 + slowness_c2 + slowness_b) / 4`` (GRASS ``r.cost -k``'s
rule), and it is blocked where any of the four is NO-GO. King's moves cost as in
:mod:`.route` (with the same diagonal-squeeze rule).

The search is A* bounded by the Euclidean distance times the smallest slowness (the
8-neighbour octile bound is *not* a lower bound here) and by the raster's landmark
tables scaled to knight's moves (:mod:`.potentials`): consistent, so the cost is exact.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.astar import NO_BOUNDS, Workspace
from service.engine.astar_kernel import CLOSED, FLAG_BITS
from service.engine.grid import Grid
from service.engine.heap import pop, push, room
from service.engine.potentials import move_bounds
from service.engine.route import PathResult
from service.engine.segments import (
    cell_of,
    entries_of_moves,
    joins_directly,
    segment_cost,
    through_centres,
)
from service.errors import NoRoute

#: Moves: 4 orthogonal, 4 diagonal, 8 knight's.
DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1, -1, -1, 1, 1, -2, -2, 2, 2], dtype=np.int64)
DC = np.array([0, 0, -1, 1, -1, 1, -1, 1, -2, 2, -2, 2, -1, 1, -1, 1], dtype=np.int64)


def crossed_cells(ra: int, ca: int, rb: int, cb: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """The two cells a knight's move ``a -> b`` passes through, in the order crossed.

    >>> crossed_cells(0, 0, 1, 2), crossed_cells(0, 0, 2, -1)
    (((0, 1), (1, 1)), ((1, 0), (1, -1)))
    """
    dr, dc = rb - ra, cb - ca
    if abs(dc) == 2:
        sc = 1 if dc > 0 else -1
        return (ra, ca + sc), (rb, ca + sc)
    sr = 1 if dr > 0 else -1
    return (ra + sr, ca), (ra + sr, cb)


def search_arrays(workspace: Workspace | None, n: int) -> tuple:
    """``(g, state, gen, parent)`` for :func:`astar_moves`: a new generation of
    ``workspace``, or of one made now (paged in as touched: cheap for a short search)."""
    ws = workspace if workspace is not None and workspace.n == n else Workspace(n)
    gen = ws.begin()
    return ws.g, ws.state, gen, ws.moves_parent


def find_path16(
    grid: Grid,
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float],
    corner_cutting: bool,
    elevation: np.ndarray | None = None,
    bounds: tuple = NO_BOUNDS,
    workspace: Workspace | None = None,
) -> PathResult:
    """The least-cost 16-neighbour path from ``start`` to ``dest`` (both passable).

    Parameters
    ----------
    grid : Grid
        Codes and slowness table (``inf`` = NO-GO).
    start, dest : (row, col)
    sampling : (res_y, res_x)
        Cell size in map units.
    corner_cutting : bool
        Allow diagonal king's moves between two NO-GO cells (knight's moves never cross
        NO-GO).
    elevation : 2-D float array, optional
        Ground height per cell (m): every move is then ``sqrt(s**2 + dz**2)`` long
        (slope-true distance, :mod:`.slope`), ``dz`` between its end cells.
    bounds : (tables, row_of), optional
        8-neighbour landmark tables of this grid (or of one nowhere dearer), for the
        bound (:func:`~.potentials.move_bounds`; the planar bounds hold in 3-D too).
    workspace : Workspace, optional
        Scratch arrays to search in (:func:`search_arrays`).

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or ``dest`` cannot be reached from ``start``.

    Examples
    --------
    >>> from service.engine.grid import grid_from_slowness
    >>> found = find_path16(grid_from_slowness(np.ones((2, 3))), (0, 0), (1, 2), (1.0, 1.0),
    ...                     False)
    >>> found.cells.tolist(), round(found.cost, 6)
    ([[0, 0], [1, 2]], 2.236068)
    """
    rows, cols = grid.shape
    lut, codes = grid.lut, grid.codes
    if elevation is None:
        heights = np.zeros((0, 0), dtype=np.float32)
    elif elevation.shape != grid.shape:
        raise ValueError(f"elevation shape {elevation.shape} is not the grid's {grid.shape}")
    else:
        heights = elevation
    if np.isinf(lut[codes[start]]) or np.isinf(lut[codes[dest]]):
        raise NoRoute(
            f"no route from cell {tuple(start)} to cell {tuple(dest)}: an endpoint is NO-GO"
        )
    one = np.zeros(1)
    aim = int(dest[0]) * cols + int(dest[1])
    target = np.array([aim], dtype=np.int64)
    src = np.array([int(start[0]) * cols + int(start[1])], dtype=np.int64)
    cost, expanded, ids = astar_moves(
        codes,
        lut,
        heights,
        src,
        one,
        target,
        one,
        aim,
        0.0,
        float(sampling[0]),
        float(sampling[1]),
        bool(corner_cutting),
        grid.min_slowness,
        16,
        *move_bounds(bounds, aim, target, one, sampling, 16, src),
        *search_arrays(workspace, rows * cols),
    )
    if ids.size == 0:
        raise NoRoute(
            f"no route from cell {tuple(start)} to cell {tuple(dest)}: it is closed off by NO-GO"
        )
    return PathResult(np.column_stack((ids // cols, ids % cols)), float(cost), int(expanded))


@numba.njit(cache=True, nogil=True, inline="always")
def _step_cost(codes, lut, ur, uc, k, su, sv, length, corner_cutting):  # pragma: no cover
    """Cost of move ``k`` from ``(ur, uc)`` (``inf`` if blocked); ``v`` is in the grid."""
    vr = ur + DR[k]
    vc = uc + DC[k]
    if k < 4:
        return length * (su + sv) / 2.0
    if k < 8:
        if not corner_cutting and lut[codes[ur, vc]] == np.inf and lut[codes[vr, uc]] == np.inf:
            return np.inf
        return length * (su + sv) / 2.0
    if DC[k] == 2 or DC[k] == -2:
        sc = DC[k] // 2
        s1 = lut[codes[ur, uc + sc]]
        s2 = lut[codes[vr, uc + sc]]
    else:
        sr = DR[k] // 2
        s1 = lut[codes[ur + sr, uc]]
        s2 = lut[codes[ur + sr, vc]]
    if s1 == np.inf or s2 == np.inf:
        return np.inf
    return length * (su + s1 + s2 + sv) / 4.0


@numba.njit(cache=True, nogil=True, inline="always")
def _bound(vr, vc, tr, tc, res_y, res_x, hscale, hoff):  # pragma: no cover - compiled
    h = np.hypot((vr - tr) * res_y, (vc - tc) * res_x) * hscale - hoff
    return h if h > 0.0 else 0.0


@numba.njit(cache=True, nogil=True, inline="always")
def _landmark_bound(v, h, tables, row_of, active, tt, dk, lscale):  # pragma: no cover
    if active.size == 0:
        return h
    row = v if row_of.size == 0 else row_of[v]
    if row < 0:
        return h
    for j in range(active.size):
        f = tables[row, active[j]]
        t = tt[j]
        if f != np.inf:
            d = lscale * (t - f if t > f else f - t) - dk[j]
            if d > h:
                h = d
    return h


@numba.njit(cache=True, nogil=True)
def astar_moves(
    codes,
    lut,
    elev,
    src,
    src_g,
    tgt,
    tgt_g,
    aim,
    hoff,
    res_y,
    res_x,
    corner_cutting,
    hscale,
    moves,
    tables,
    row_of,
    active,
    tt,
    dk,
    lscale,
    g,
    state,
    gen,
    parent,
):  # pragma: no cover - compiled
    """A* from the sources ``src`` (at costs ``src_g``) until a virtual node, reached from
    each target cell ``tgt`` at cost ``tgt_g``, settles; ``(cost, expanded, ids)`` with
    ``ids`` the cells from a source to the target cell the path ends at. ``moves`` is 16,
    or 8 for the king's moves alone (slope-true 8-neighbour routes from points,
    :mod:`.slope_points`).

    The bound is the larger of ``hscale * euclid(v, aim) - hoff`` (for a target point in
    cell ``aim`` that is consistent with ``hoff`` half a cell diagonal times ``hscale``,
    as for the 8-neighbour kernel, :func:`~.astar.point_target`) and, per landmark
    column ``k`` of ``tables`` (the 8-neighbour tables, :mod:`.landmarks`; none if
    ``tt`` is empty), ``lscale * |tt[k] - F(v)| - dk[k]``, floored at 0: see
    :func:`~.potentials.move_bounds`.

    ``g, state, gen, parent``: :func:`search_arrays`; a cell is untouched unless
    ``state >> FLAG_BITS`` is ``gen``, so nothing is cleared before a search."""
    rows, cols = codes.shape
    n = rows * cols
    stamp = np.uint32(gen << FLAG_BITS)
    closed = np.uint32(stamp | CLOSED)
    length = np.empty(16, dtype=np.float64)
    for k in range(16):
        length[k] = np.hypot(DR[k] * res_y, DC[k] * res_x)
    tr = aim // cols
    tc = aim - tr * cols
    hkey = np.empty(1024 + src.size, dtype=np.float64)
    hnode = np.empty(hkey.size, dtype=np.int32)
    size = 0
    for i in range(src.size):
        v = src[i]
        if state[v] != stamp or src_g[i] < g[v]:
            g[v] = src_g[i]
            state[v] = stamp
            parent[v] = -1
            vr = v // cols
            h = _bound(vr, v - vr * cols, tr, tc, res_y, res_x, hscale, hoff)
            h = _landmark_bound(v, h, tables, row_of, active, tt, dk, lscale)
            push(hkey, hnode, size, src_g[i] + h, v)
            size += 1
    expanded = 0
    best_entry = -1
    state[n] = stamp
    g[n] = np.inf
    while size > 0:
        u, _, size = pop(hkey, hnode, size)
        if state[u] == closed:
            continue
        state[u] = closed
        if u == n:
            break
        expanded += 1
        ur = u // cols
        uc = u - ur * cols
        if size + 17 > hkey.size:
            hkey, hnode = room(hkey, hnode, size + 17)
        for i in range(tgt.size):
            if tgt[i] == u and g[u] + tgt_g[i] < g[n]:
                g[n] = g[u] + tgt_g[i]
                best_entry = u
                push(hkey, hnode, size, g[n], n)
                size += 1
        su = lut[codes[ur, uc]]
        for k in range(moves):
            vr = ur + DR[k]
            vc = uc + DC[k]
            if vr < 0 or vr >= rows or vc < 0 or vc >= cols:
                continue
            v = vr * cols + vc
            sv_state = state[v]
            if sv_state == closed:
                continue
            sv = lut[codes[vr, vc]]
            if sv == np.inf:
                continue
            step = length[k]
            if elev.shape[0] > 0:
                dz = np.float64(elev[vr, vc]) - np.float64(elev[ur, uc])
                if dz == dz:  # NaN: an unknown height counts the move as level
                    step = np.sqrt(step * step + dz * dz)
            nd = g[u] + _step_cost(codes, lut, ur, uc, k, su, sv, step, corner_cutting)
            if sv_state == stamp and nd >= g[v]:
                continue
            if nd == np.inf:
                continue
            g[v] = nd
            state[v] = stamp
            parent[v] = k
            h = _bound(vr, vc, tr, tc, res_y, res_x, hscale, hoff)
            h = _landmark_bound(v, h, tables, row_of, active, tt, dk, lscale)
            push(hkey, hnode, size, nd + h, v)
            size += 1
    if state[n] != closed:
        return np.inf, expanded, np.empty(0, dtype=np.int64)
    count = 1
    node = best_entry
    while parent[node] >= 0:
        k = parent[node]
        node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
        count += 1
    ids = np.empty(count, dtype=np.int64)
    node = best_entry
    for i in range(count - 1, -1, -1):
        ids[i] = node
        if i > 0:
            k = parent[node]
            node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
    return g[n], expanded, ids


def find_path16_points(
    grid: Grid,
    start,
    dest,
    sampling: tuple[float, float],
    corner_cutting: bool,
    bounds: tuple = NO_BOUNDS,
    workspace: Workspace | None = None,
) -> PathResult:
    """The least-cost 16-neighbour path between two *points* (centre coordinates,
    :mod:`.segments`), planar: each joins the graph at its cell's centre and the centres
    of that cell's 16 neighbours (a point on a move's segment: at that segment's ends),
    the two directly as :func:`~.segments.joins_directly` says. ``bounds`` and
    ``workspace``: as for :func:`find_path16`.

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or the destination cannot be reached.
    """
    rows, cols = grid.shape
    res_y, res_x = float(sampling[0]), float(sampling[1])
    cc = bool(corner_cutting)
    p, q = (float(start[0]), float(start[1])), (float(dest[0]), float(dest[1]))
    a = cell_of(p[0], p[1], rows, cols)
    b = cell_of(q[0], q[1], rows, cols)
    if np.isinf(grid.lut[grid.codes[a]]) or np.isinf(grid.lut[grid.codes[b]]):
        raise NoRoute(f"no route from cell {a} to cell {b}: an endpoint is NO-GO")
    ends = []
    for point, cell in ((p, a), (q, b)):
        if point == (float(cell[0]), float(cell[1])):
            ends.append((np.array([cell[0] * cols + cell[1]], dtype=np.int64), np.zeros(1)))
        else:
            ends.append(
                entries_of_moves(point[0], point[1], grid.codes, grid.lut, res_y, res_x, cc, DR, DC)
            )
    (s_ids, s_cost), (d_ids, d_cost) = ends
    hscale = grid.min_slowness
    hoff = hscale * float(np.hypot(res_y, res_x)) / 2.0
    aim = b[0] * cols + b[1]
    cost, expanded, ids = astar_moves(
        grid.codes,
        grid.lut,
        np.zeros((0, 0), dtype=np.float32),
        s_ids,
        s_cost,
        d_ids,
        d_cost,
        aim,
        hoff,
        res_y,
        res_x,
        cc,
        hscale,
        16,
        *move_bounds(bounds, aim, d_ids, d_cost, sampling, 16, s_ids),
        *search_arrays(workspace, rows * cols),
    )
    direct = np.inf
    if joins_directly(p, q, grid.shape, DR, DC):
        direct = segment_cost(p[0], p[1], q[0], q[1], grid.codes, grid.lut, res_y, res_x, cc)
    if direct <= cost:
        cost, ids = direct, np.zeros(0, dtype=np.int64)
    if not np.isfinite(cost):
        raise NoRoute(f"no route from cell {a} to cell {b}: it is closed off by NO-GO")
    chain = np.column_stack((ids // cols, ids % cols)).astype(np.int64)
    pts = through_centres(p, chain, q)
    cells = np.vstack(([a], chain, [b])).astype(np.int64)
    keep = np.ones(len(cells), dtype=bool)
    keep[1:] = (np.diff(cells, axis=0) != 0).any(axis=1)
    return PathResult(cells[keep], float(cost), int(expanded), pts, ids)
