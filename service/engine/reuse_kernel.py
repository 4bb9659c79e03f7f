"""The compiled core of a time step read off a saved tree (:mod:`.reuse`, :mod:`.router`).

A unit walking toward a destination whose tree the cache holds costs one lookup (are
its start's entries settled, or bounded by the frontier? which is cheapest?), the chain
of cells to the root, and the polyline through them. In NumPy that is a dozen small
array operations, each a microsecond or more of dispatch; here it is two calls.

Each kernel is held equal, by ``tests/engine/test_reuse_kernel.py``, to the plain
NumPy version beside the code that calls it: :func:`lookup` to
:meth:`~.reuse.SearchTree.lookup_point_reference`, :func:`frontier_low` to
:meth:`~.reuse.FrontierBound.reference` (``frontier - astar.bound_at``),
:func:`polyline` to :func:`.points.polyline`. The heuristic is the search kernel's own
(:func:`~.astar_kernel.heuristic`), so a bound here is the bound the search used.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.astar_kernel import CLOSED, DC, DIRECTION, DR, ROOT, heuristic, target_row

#: What :func:`lookup` found: nothing exact, the direct segment, or a chain of cells.
MISS, DIRECT, CHAIN = 0, 1, 2

#: Relative and absolute slack a frontier bound must clear (as the reference's).
_REL, _ABS = 1e-12, 1e-12


@numba.njit(cache=True, nogil=True)
def frontier_low(
    frontier, aim, hoff, dk, ids, cols, res_y, res_x, hscale, tables, row_of
):  # pragma: no cover - compiled
    """``frontier - h(ids)``: the least cost to the root of cells a search toward the
    point in cell ``aim`` (shifts ``hoff``, ``dk``) left unsettled at key ``frontier``."""
    tr, tc, hy, hx, hd, tt, k_count = target_row(aim, cols, res_y, res_x, hscale, tables, row_of)
    out = np.empty(ids.size, dtype=np.float64)
    for i in range(ids.size):
        v = ids[i]
        vr = v // cols
        h = heuristic(
            v, vr, v - vr * cols, tr, tc, hy, hx, hd, hoff, tables, row_of, tt, dk, k_count
        )
        out[i] = frontier - h
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _settled(ids, flag, cell_id):  # pragma: no cover - compiled
    """Index of ``cell_id`` in the sorted ``ids`` if it is settled there, else -1."""
    if ids.size == 0:
        return -1
    i = np.searchsorted(ids, cell_id)
    if i < ids.size and ids[i] == cell_id and (flag[i] & CLOSED) != 0:
        return i
    return -1


@numba.njit(cache=True, nogil=True)
def find_on_path(path_ids, hint, cell_id):  # pragma: no cover - compiled
    """The first ``k`` with ``path_ids[k] == cell_id`` in the 256 after ``hint``, else in
    the whole path, else ``-1`` (where a unit walking the path will be, looked at first)."""
    n = path_ids.size
    for k in range(hint, min(hint + 256, n)):
        if path_ids[k] == cell_id:
            return k
    for k in range(n):
        if path_ids[k] == cell_id:
            return k
    return -1


@numba.njit(cache=True, nogil=True)
def walk_to_root(ids, flag, start, cols):  # pragma: no cover - compiled
    """The chain of cell ids from the settled ``start`` along its parents to a root."""
    out = np.empty(64, dtype=np.int64)
    n = 0
    node = start
    while True:
        if n == out.size:
            grown = np.empty(2 * out.size, dtype=np.int64)
            grown[:n] = out[:n]
            out = grown
        out[n] = node
        n += 1
        k = flag[np.searchsorted(ids, node)] & DIRECTION
        if k == ROOT:
            return out[:n]
        node = (node // cols - DR[k]) * cols + (node % cols - DC[k])


@numba.njit(cache=True, nogil=True)
def lookup(
    centre,
    ent,
    ent_cost,
    direct,
    cols,
    ids,
    g,
    flag,
    path_ids,
    path_cost,
    hint,
    bounded,
    frontier,
    aim,
    hoff,
    dk,
    res_y,
    res_x,
    hscale,
    tables,
    row_of,
):  # pragma: no cover - compiled
    """``(kind, cost, chain, k)``: the exact path from a start point to the tree's root.

    ``centre`` is the start's cell id when the start is that cell's centre and no direct
    segment joins the destination (one settled cell answers), else -1; ``ent`` and
    ``ent_cost`` the start's entries. ``bounded`` says whether the frontier bound
    (``frontier``, ``aim``, ``hoff``, ``dk``) may prove unsettled entries no cheaper.
    ``kind`` is :data:`MISS` (no exact answer here), :data:`DIRECT` or :data:`CHAIN`
    (``chain`` the cell ids to the root); ``k`` is where the chain begins on the saved
    path (-1: walked off the tree).
    """
    empty = np.zeros(0, dtype=np.int64)
    if centre >= 0:
        k = find_on_path(path_ids, hint, centre)
        if k >= 0:
            return CHAIN, path_cost[k], path_ids[k:], k
        i = _settled(ids, flag, centre)
        if i >= 0:
            return CHAIN, g[i], walk_to_root(ids, flag, ids[i], cols), -1
    m = ent.size
    if m == 0:
        return MISS, np.inf, empty, -1
    best = np.inf
    best_i = 0
    unsettled = 0
    for j in range(m):
        i = _settled(ids, flag, ent[j])
        if i < 0:
            unsettled += 1
            continue
        total = g[i] + ent_cost[j]
        if total < best:
            best = total
            best_i = j
    if unsettled:
        if not bounded:
            return MISS, np.inf, empty, -1
        loose = np.empty(unsettled, dtype=np.int64)
        loose_cost = np.empty(unsettled, dtype=np.float64)
        n = 0
        for j in range(m):
            if _settled(ids, flag, ent[j]) < 0:
                loose[n] = ent[j]
                loose_cost[n] = ent_cost[j]
                n += 1
        low = frontier_low(
            frontier, aim, hoff, dk, loose, cols, res_y, res_x, hscale, tables, row_of
        )
        need = best * (1 + _REL) + _ABS
        for j in range(unsettled):
            if not low[j] + loose_cost[j] >= need:
                return MISS, np.inf, empty, -1
    if direct <= best and direct < np.inf:  # (a frontier of inf proves unreachable)
        return DIRECT, direct, empty, -1
    if not np.isfinite(best):
        return MISS, np.inf, empty, -1
    k = find_on_path(path_ids, hint, ent[best_i])
    if k >= 0:
        return CHAIN, best, path_ids[k:], k
    return CHAIN, best, walk_to_root(ids, flag, ent[best_i], cols), -1


@numba.njit(cache=True, nogil=True)
def polyline(pr, pc, qr, qc, ar, ac, br, bc, chain, cols):  # pragma: no cover - compiled
    """``(points, cells)`` of the path ``[P, centres of chain, Q]`` without repeated
    points, and the cells of its vertices (``a``, the chain, ``b``) without repeats."""
    n = chain.size
    pts = np.empty((n + 2, 2), dtype=np.float64)
    cells = np.empty((n + 2, 2), dtype=np.int64)
    np_ = 0
    nc = 0
    for i in range(n + 2):
        if i == 0:
            r, c = ar, ac
            x, y = pr, pc
        elif i == n + 1:
            r, c = br, bc
            x, y = qr, qc
        else:
            v = chain[i - 1]
            r = v // cols
            c = v - r * cols
            x, y = float(r), float(c)
        if np_ == 0 or x != pts[np_ - 1, 0] or y != pts[np_ - 1, 1]:
            pts[np_, 0] = x
            pts[np_, 1] = y
            np_ += 1
        if nc == 0 or r != cells[nc - 1, 0] or c != cells[nc - 1, 1]:
            cells[nc, 0] = r
            cells[nc, 1] = c
            nc += 1
    return pts[:np_], cells[:nc]
