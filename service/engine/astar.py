"""The compiled search kernel: A* over the 8-connected cell graph, rooted at the destination.

One kernel serves every engine: plain Dijkstra (no heuristic), A* with the octile
bound, A* with landmark tables (ALT), windowed search and resumed search. Searches
run *from the destination toward the start* (the graph is symmetric), so the tree a
search leaves behind holds, for every settled cell, its exact cost to the
destination and the first step toward it: exactly what a unit walking toward that
destination needs at its next time step (see :mod:`service.engine.reuse`).

Exactness: with a consistent heuristic every settled cell has its exact cost. The
octile distance times the smallest slowness is consistent (a step of length ``s``
costs at least ``s * min_slowness``); landmark tables are checked to be 1-Lipschitz in
the step costs (:mod:`service.engine.landmarks`), which makes ``|F(t) - F(v)|``
consistent; the maximum of consistent bounds is consistent.

Scratch arrays live in a :class:`Workspace` reused across searches: a cell's entries
count only when the generation in its ``state`` word equals the search's, so a search
costs what it touches, not the raster's size. The queue is a 4-ary heap with lazy deletion (an
improved cell is pushed again; stale entries are skipped when popped), which avoids
the random writes of a decrease-key position table.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.heap import grow, push, sift_down

# Neighbour offsets; the first four are orthogonal, the rest diagonal.
DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)

FOUND, EXHAUSTED, BORDER, BUDGET = 0, 1, 2, 3
ROOT = 8  # ``flag & DIRECTION`` of a root: no parent
DIRECTION = 15
CLOSED = 16  # ``flag`` bit of a settled cell

#: No landmark bounds: empty ``(tables, row_of)``.
NO_BOUNDS = (np.zeros((0, 1), dtype=np.float32), np.zeros(0, dtype=np.int32))
FLAG_BITS = 5  # a cell's state word: generation << FLAG_BITS | flag
FLAG_MASK = (1 << FLAG_BITS) - 1
_GEN_LIMIT = (1 << (32 - FLAG_BITS)) - 1


class Workspace:
    """Scratch arrays for searches on a grid of ``n`` cells (12 bytes a cell, lazily paged).

    ``state[v]`` packs the generation that last touched cell ``v`` and its flag (the
    direction of the step from its parent, or :data:`ROOT`; plus :data:`CLOSED`);
    ``g`` (cost to the root) and the flag are valid only when that generation is the
    current one. ``visited[:nvis]`` lists those cells.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.g = np.empty(n, dtype=np.float64)
        self.state = np.zeros(n, dtype=np.uint32)
        self.hkey = np.empty(4096, dtype=np.float64)
        self.hnode = np.empty(4096, dtype=np.int32)
        self.size = 0
        self.visited = np.empty(4096, dtype=np.int64)
        self.nvis = 0
        self.gen = 0

    @property
    def nbytes(self) -> int:
        arrays = (self.g, self.state, self.hkey, self.hnode, self.visited)
        return int(sum(a.nbytes for a in arrays))

    def begin(self) -> int:
        """Start a new search generation (clears the states once every 134 million)."""
        self.gen += 1
        if self.gen >= _GEN_LIMIT:
            self.state[:] = 0
            self.gen = 1
        self.size = 0
        self.nvis = 0
        return self.gen

    def saved(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The search so far: visited cell ids (sorted), their ``g`` and ``flag``."""
        ids = np.sort(self.visited[: self.nvis])
        return ids, self.g[ids], (self.state[ids] & FLAG_MASK).astype(np.int8)

    @property
    def flag(self) -> np.ndarray:
        """Flags of every cell (meaningful for this generation's cells only)."""
        return (self.state & FLAG_MASK).astype(np.int8)


def seed_roots(ws: Workspace, roots: np.ndarray, target: int, cols: int, res_y: float,
               res_x: float, hscale: float, bounds: tuple = NO_BOUNDS) -> None:
    """Start a fresh generation with the roots (cost 0) in the queue.

    ``bounds`` is ``(tables, row_of)`` of landmark potentials
    (:attr:`~service.engine.landmarks.Landmarks.bounds`), or :data:`NO_BOUNDS`.
    """
    ws.begin()
    tables, row_of = bounds
    ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = _seed(
        roots, target, cols, res_y, res_x, hscale, tables, row_of, ws.g, ws.state, ws.gen,
        ws.hkey, ws.hnode, ws.visited)


def resume(ws: Workspace, ids: np.ndarray, g: np.ndarray, flag: np.ndarray, target: int,
           cols: int, res_y: float, res_x: float, hscale: float,
           bounds: tuple = NO_BOUNDS) -> None:
    """Restore a saved search (from :meth:`Workspace.saved`) toward a new target."""
    ws.begin()
    tables, row_of = bounds
    ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = _restore(
        ids, g, flag, target, cols, res_y, res_x, hscale, tables, row_of, ws.g, ws.state,
        ws.gen, ws.hkey, ws.hnode, ws.visited)


def run(ws: Workspace, codes: np.ndarray, lut: np.ndarray, target: int,
        window: tuple[int, int, int, int], open_sides: tuple[bool, bool, bool, bool],
        res_y: float, res_x: float, corner_cutting: bool, hscale: float,
        bounds: tuple = NO_BOUNDS, budget: int = 0) -> tuple[int, float, int]:
    """Continue the search until ``target`` settles; ``(status, cost, cells expanded)``.

    ``status`` is :data:`FOUND`, :data:`EXHAUSTED` (the target, if any, is unreachable
    inside the window), :data:`BORDER` (a cell on an open side of the window settled
    first: the window may be too small to prove the path optimal) or :data:`BUDGET`
    (more than ``budget`` cells expanded, when ``budget > 0``: the search is abandoned).
    """
    r0, r1, c0, c1 = window
    top, bottom, left, right = open_sides
    tables, row_of = bounds
    status, cost, expanded, ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = _run(
        codes, lut, target, r0, r1, c0, c1, top, bottom, left, right, res_y, res_x,
        corner_cutting, hscale, tables, row_of, ws.g, ws.state, ws.gen, ws.hkey, ws.hnode,
        ws.size, ws.visited, ws.nvis, int(budget))
    return int(status), float(cost), int(expanded)


def trace(ws: Workspace, start: int, cols: int) -> np.ndarray:
    """The path of cells ``(n, 2)`` from ``start`` along the search tree to its root."""
    ids = trace_ids(ws, start, cols)
    return np.column_stack((ids // cols, ids % cols))


def trace_ids(ws: Workspace, start: int, cols: int) -> np.ndarray:
    """The flat ids of the path from ``start`` along the search tree to its root."""
    return _trace(ws.state, start, cols)


# -- compiled kernels -------------------------------------------------------------------


@numba.njit(cache=True, nogil=True, inline="always")
def _octile(a, b, hy, hx, hd):  # pragma: no cover - compiled
    if a < b:
        return a * hd + (b - a) * hx
    return b * hd + (a - b) * hy


@numba.njit(cache=True, nogil=True, inline="always")
def _heuristic(v, vr, vc, tr, tc, hy, hx, hd, tables, row_of, tt,
               k_count):  # pragma: no cover
    if tr < 0:
        return 0.0
    h = _octile(abs(vr - tr), abs(vc - tc), hy, hx, hd)
    if k_count == 0:
        return h
    row = v if row_of.size == 0 else row_of[v]
    if row < 0:
        return h
    for k in range(k_count):
        t = tt[k]
        f = tables[row, k]
        if t != np.inf and f != np.inf:
            d = t - f if t > f else f - t
            if d > h:
                h = d
    return h


@numba.njit(cache=True, nogil=True)
def _target_row(target, cols, res_y, res_x, hscale, tables, row_of):  # pragma: no cover
    """Per-search heuristic constants: target row/col, scaled step lengths, table row."""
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
def _seed(roots, target, cols, res_y, res_x, hscale, tables, row_of, g, state, gen, hkey,
          hnode, visited):  # pragma: no cover
    tr, tc, hy, hx, hd, tt, k_count = _target_row(target, cols, res_y, res_x, hscale, tables,
                                                  row_of)
    hkey = grow(hkey, roots.size)
    hnode = grow(hnode, roots.size)
    visited = grow(visited, roots.size)
    size = 0
    nvis = 0
    for i in range(roots.size):
        v = roots[i]
        if state[v] >> FLAG_BITS == gen:
            continue
        state[v] = (gen << FLAG_BITS) | ROOT
        g[v] = 0.0
        visited[nvis] = v
        nvis += 1
        h = _heuristic(v, v // cols, v % cols, tr, tc, hy, hx, hd, tables, row_of, tt,
                       k_count)
        push(hkey, hnode, size, h, v)
        size += 1
    return hkey, hnode, visited, size, nvis


@numba.njit(cache=True, nogil=True)
def _restore(ids, gs, flags, target, cols, res_y, res_x, hscale, tables, row_of, g, state, gen,
             hkey, hnode, visited):  # pragma: no cover
    tr, tc, hy, hx, hd, tt, k_count = _target_row(target, cols, res_y, res_x, hscale, tables,
                                                  row_of)
    n = ids.size
    hkey = grow(hkey, n)
    hnode = grow(hnode, n)
    visited = grow(visited, n)
    size = 0
    for i in range(n):
        v = ids[i]
        state[v] = (gen << FLAG_BITS) | flags[i]
        g[v] = gs[i]
        visited[i] = v
        if not flags[i] & CLOSED:
            h = _heuristic(v, v // cols, v % cols, tr, tc, hy, hx, hd, tables, row_of, tt,
                       k_count)
            push(hkey, hnode, size, gs[i] + h, v)
            size += 1
    return hkey, hnode, visited, size, n


@numba.njit(cache=True, nogil=True)
def _run(codes, lut, target, r0, r1, c0, c1, top, bottom, left, right, res_y, res_x,
         corner_cutting, hscale, tables, row_of, g, state, gen, hkey, hnode, size, visited,
         nvis, budget):  # pragma: no cover
    cols = codes.shape[1]
    flat = codes.ravel()
    tr, tc, hy, hx, hd, tt, k_count = _target_row(target, cols, res_y, res_x, hscale, tables,
                                                  row_of)
    half = np.empty(8, dtype=np.float64)
    for k in range(8):
        half[k] = np.hypot(DR[k] * res_y, DC[k] * res_x) / 2.0
    off = DR * cols + DC
    stamp = np.uint32(gen << FLAG_BITS)
    expanded = 0
    while size > 0:
        u = hnode[0]
        size -= 1
        if size > 0:
            sift_down(hkey, hnode, size, hkey[size], hnode[size])
        su_state = state[u]
        if su_state & CLOSED:
            continue  # a stale entry: u was settled through a cheaper one
        state[u] = su_state | CLOSED
        expanded += 1
        if budget > 0 and expanded > budget:
            return BUDGET, g[u], expanded, hkey, hnode, visited, size, nvis
        gu = g[u]
        found = u == target
        ur = u // cols
        uc = u - ur * cols
        if not found and ((top and ur == r0) or (bottom and ur == r1 - 1)
                          or (left and uc == c0) or (right and uc == c1 - 1)):
            state[u] = su_state  # not settled after all: a resumed search must expand it
            return BORDER, gu, expanded, hkey, hnode, visited, size, nvis
        inner = r0 < ur < r1 - 1 and c0 < uc < c1 - 1
        if size + 8 > hkey.size:
            hkey = grow(hkey, size + 8)
            hnode = grow(hnode, size + 8)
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
            h = _heuristic(v, vr, vc, tr, tc, hy, hx, hd, tables, row_of, tt,
                       k_count)
            push(hkey, hnode, size, nd + h, v)
            size += 1
        if found:
            # The target's steps are relaxed before returning: every settled cell's
            # neighbours are then queued, which a resumed search relies on.
            return FOUND, gu, expanded, hkey, hnode, visited, size, nvis
    return EXHAUSTED, np.inf, expanded, hkey, hnode, visited, size, nvis




@numba.njit(cache=True, nogil=True)
def _trace(state, start, cols):  # pragma: no cover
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
