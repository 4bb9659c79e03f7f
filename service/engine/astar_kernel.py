"""The compiled core of :mod:`.astar`: constants of a cell's state word and the kernels.

Kept apart from the Python side (:class:`~service.engine.astar.Workspace` and the
functions that drive a search) so each file reads on its own; only :mod:`.astar` calls
these.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.heap import grow, push, sift_down

# Neighbour offsets; the first four are orthogonal, the rest diagonal.
DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)

FOUND, EXHAUSTED, BORDER, BUDGET, STOPPED = 0, 1, 2, 3, 4
ROOT = 8  # ``flag & DIRECTION`` of a root: no parent
DIRECTION = 15
CLOSED = 16  # ``flag`` bit of a settled cell

#: No landmark bounds: empty ``(tables, row_of)``.
NO_BOUNDS = (np.zeros((0, 1), dtype=np.float32), np.zeros(0, dtype=np.int32))
FLAG_BITS = 5  # a cell's state word: generation << FLAG_BITS | flag
FLAG_MASK = (1 << FLAG_BITS) - 1
GEN_LIMIT = (1 << (32 - FLAG_BITS)) - 1


@numba.njit(cache=True, nogil=True, inline="always")
def octile(a, b, hy, hx, hd):  # pragma: no cover - compiled
    if a < b:
        return a * hd + (b - a) * hx
    return b * hd + (a - b) * hy


@numba.njit(cache=True, nogil=True, inline="always")
def heuristic(
    v, vr, vc, tr, tc, hy, hx, hd, hoff, tables, row_of, tt, dk, k_count
):  # pragma: no cover
    # ``hoff`` and ``dk`` shift the bounds down for a target that is a point rather than
    # the aim's centre (see :func:`service.engine.astar.point_target`); a consistent
    # bound minus a constant, floored at 0, is still consistent.
    if tr < 0:
        return 0.0
    h = octile(abs(vr - tr), abs(vc - tc), hy, hx, hd) - hoff
    if k_count > 0:
        row = v if row_of.size == 0 else row_of[v]
        if row >= 0:
            for k in range(k_count):
                t = tt[k]
                f = tables[row, k]
                if t != np.inf and f != np.inf and dk[k] != np.inf:
                    d = (t - f if t > f else f - t) - dk[k]
                    if d > h:
                        h = d
    return h if h > 0.0 else 0.0


@numba.njit(cache=True, nogil=True)
def target_row(target, cols, res_y, res_x, hscale, tables, row_of):  # pragma: no cover
    """Per-search heuristic constants: aim row/col, scaled step lengths, table row.

    ``target`` here is the cell the heuristic aims at (the search's target cell, or the
    cell holding a target point)."""
    k_count = tables.shape[1] if tables.shape[0] > 0 else 0
    tt = np.empty(max(k_count, 1), dtype=np.float64)
    tr = -1
    tc = -1
    if target >= 0:
        tr = target // cols
        tc = target - tr * cols
        row = target if row_of.size == 0 or k_count == 0 else row_of[target]
        if row < 0:
            k_count = 0  # the target's region has no landmarks
        for k in range(k_count):
            tt[k] = tables[row, k]
    hy = res_y * hscale
    hx = res_x * hscale
    hd = np.hypot(res_y, res_x) * hscale
    return tr, tc, hy, hx, hd, tt, k_count


@numba.njit(cache=True, nogil=True)
def relax_target(
    u, gu, target, ent_ids, ent_cost, g, state, gen, hkey, hnode, size
):  # pragma: no cover
    """Relax the virtual target from the settled cell ``u`` if ``u`` is one of its entries;
    returns the new heap size (the caller keeps one free heap slot)."""
    for i in range(ent_ids.size):
        if ent_ids[i] == u:
            nd = gu + ent_cost[i]
            if state[target] >> FLAG_BITS != gen or nd < g[target]:
                g[target] = nd
                state[target] = (gen << FLAG_BITS) | ROOT
                push(hkey, hnode, size, nd, target)
                size += 1
    return size


@numba.njit(cache=True, nogil=True)
def seed(
    roots,
    g0,
    target,
    aim,
    hoff,
    dk,
    cols,
    res_y,
    res_x,
    hscale,
    tables,
    row_of,
    g,
    state,
    gen,
    hkey,
    hnode,
    visited,
):  # pragma: no cover
    tr, tc, hy, hx, hd, tt, k_count = target_row(aim, cols, res_y, res_x, hscale, tables, row_of)
    hkey = grow(hkey, roots.size)
    hnode = grow(hnode, roots.size)
    visited = grow(visited, roots.size)
    size = 0
    nvis = 0
    for i in range(roots.size):
        v = roots[i]
        if state[v] >> FLAG_BITS == gen:
            if g0[i] >= g[v]:
                continue
        else:
            visited[nvis] = v
            nvis += 1
        state[v] = (gen << FLAG_BITS) | ROOT
        g[v] = g0[i]
        h = heuristic(
            v, v // cols, v % cols, tr, tc, hy, hx, hd, hoff, tables, row_of, tt, dk, k_count
        )
        push(hkey, hnode, size, g0[i] + h, v)
        size += 1
    return hkey, hnode, visited, size, nvis


@numba.njit(cache=True, nogil=True)
def restore(
    ids,
    gs,
    flags,
    target,
    aim,
    hoff,
    dk,
    ent_ids,
    ent_cost,
    cols,
    res_y,
    res_x,
    hscale,
    tables,
    row_of,
    g,
    state,
    gen,
    hkey,
    hnode,
    visited,
):  # pragma: no cover
    tr, tc, hy, hx, hd, tt, k_count = target_row(aim, cols, res_y, res_x, hscale, tables, row_of)
    n = ids.size
    hkey = grow(hkey, n + ent_ids.size)
    hnode = grow(hnode, n + ent_ids.size)
    visited = grow(visited, n)
    size = 0
    for i in range(n):
        v = ids[i]
        state[v] = (gen << FLAG_BITS) | flags[i]
        g[v] = gs[i]
        visited[i] = v
        if not flags[i] & CLOSED:
            h = heuristic(
                v, v // cols, v % cols, tr, tc, hy, hx, hd, hoff, tables, row_of, tt, dk, k_count
            )
            push(hkey, hnode, size, gs[i] + h, v)
            size += 1
    for i in range(ent_ids.size):  # entries the saved search settled reach the target now
        u = ent_ids[i]
        if state[u] >> FLAG_BITS == gen and state[u] & CLOSED:
            size = relax_target(
                u, g[u], target, ent_ids, ent_cost, g, state, gen, hkey, hnode, size
            )
    return hkey, hnode, visited, size, n


@numba.njit(cache=True, nogil=True)
def expand(
    codes,
    lut,
    target,
    aim,
    hoff,
    dk,
    ent_ids,
    ent_cost,
    r0,
    r1,
    c0,
    c1,
    top,
    bottom,
    left,
    right,
    res_y,
    res_x,
    corner_cutting,
    hscale,
    tables,
    row_of,
    g,
    state,
    gen,
    hkey,
    hnode,
    size,
    visited,
    nvis,
    budget,
    stop_key,
    stop_after,
):  # pragma: no cover
    """Settle cells in key order until the target settles (``FOUND``), or, before a pop,
    the least key in the queue exceeds ``stop_key`` or ``stop_after > 0`` cells were
    expanded (``STOPPED``; the cost returned is that least key: every open cell's key is
    at least that, which is what a saved search's frontier bound needs). Stopping before
    a pop leaves every settled cell's neighbours queued, so the search can be resumed."""
    cols = codes.shape[1]
    flat = codes.ravel()
    virtual = flat.size  # the id of a target point (a slot past the cells)
    tr, tc, hy, hx, hd, tt, k_count = target_row(aim, cols, res_y, res_x, hscale, tables, row_of)
    half = np.empty(8, dtype=np.float64)
    for k in range(8):
        half[k] = np.hypot(DR[k] * res_y, DC[k] * res_x) / 2.0
    off = DR * cols + DC
    stamp = np.uint32(gen << FLAG_BITS)
    expanded = 0
    while size > 0:
        if hkey[0] > stop_key or (stop_after > 0 and expanded >= stop_after):
            return STOPPED, hkey[0], expanded, hkey, hnode, visited, size, nvis
        u = hnode[0]
        size -= 1
        if size > 0:
            sift_down(hkey, hnode, size, hkey[size], hnode[size])
        su_state = state[u]
        if su_state & CLOSED:
            continue  # a stale entry: u was settled through a cheaper one
        if u == virtual:
            state[u] = su_state | CLOSED
            return FOUND, g[u], expanded, hkey, hnode, visited, size, nvis
        state[u] = su_state | CLOSED
        expanded += 1
        if budget > 0 and expanded > budget:
            return BUDGET, g[u], expanded, hkey, hnode, visited, size, nvis
        gu = g[u]
        found = u == target
        ur = u // cols
        uc = u - ur * cols
        if not found and (
            (top and ur == r0)
            or (bottom and ur == r1 - 1)
            or (left and uc == c0)
            or (right and uc == c1 - 1)
        ):
            state[u] = su_state  # not settled after all: a resumed search must expand it
            return BORDER, gu, expanded, hkey, hnode, visited, size, nvis
        inner = r0 < ur < r1 - 1 and c0 < uc < c1 - 1
        if size + 9 > hkey.size:
            hkey = grow(hkey, size + 9)
            hnode = grow(hnode, size + 9)
        if ent_ids.size > 0 and abs(ur - tr) <= 1 and abs(uc - tc) <= 1:
            size = relax_target(u, gu, target, ent_ids, ent_cost, g, state, gen, hkey, hnode, size)
        su = lut[flat[u]]
        for k in range(8):
            vr = ur + DR[k]
            vc = uc + DC[k]
            if not inner and (vr < r0 or vr >= r1 or vc < c0 or vc >= c1):
                continue
            v = u + off[k]
            sv_state = state[v]
            fresh = sv_state >> FLAG_BITS != gen
            if not fresh and sv_state & CLOSED:
                continue
            sv = lut[flat[v]]
            if sv == np.inf:
                continue
            if k >= 4 and not corner_cutting:
                if lut[flat[u + DC[k]]] == np.inf and lut[flat[u + off[k] - DC[k]]] == np.inf:
                    continue
            nd = gu + half[k] * (su + sv)
            if fresh:
                if nvis == visited.size:
                    visited = grow(visited, nvis + 1)
                visited[nvis] = v
                nvis += 1
            elif nd >= g[v]:
                continue
            g[v] = nd
            state[v] = stamp | k
            h = heuristic(v, vr, vc, tr, tc, hy, hx, hd, hoff, tables, row_of, tt, dk, k_count)
            push(hkey, hnode, size, nd + h, v)
            size += 1
        if found:
            # The target's steps are relaxed before returning: every settled cell's
            # neighbours are then queued, which a resumed search relies on.
            return FOUND, gu, expanded, hkey, hnode, visited, size, nvis
    return EXHAUSTED, np.inf, expanded, hkey, hnode, visited, size, nvis


@numba.njit(cache=True, nogil=True)
def trace_path(state, start, cols):  # pragma: no cover
    n = 0
    node = start
    while state[node] & DIRECTION != ROOT:
        k = state[node] & DIRECTION
        node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
        n += 1
    out = np.empty(n + 1, dtype=np.int64)
    node = start
    for i in range(n + 1):
        out[i] = node
        if i < n:
            k = state[node] & DIRECTION
            node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
    return out
