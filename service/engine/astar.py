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

from dataclasses import dataclass, field

import numpy as np

from service.engine import astar_kernel as kernel
from service.engine.astar_kernel import (
    BORDER,
    BUDGET,
    CLOSED,
    DC,
    DIRECTION,
    DR,
    EXHAUSTED,
    FLAG_BITS,
    FLAG_MASK,
    FOUND,
    GEN_LIMIT,
    NO_BOUNDS,
    ROOT,
    STOPPED,
)
from service.engine.potentials import landmark_shift

__all__ = [
    "BORDER",
    "BUDGET",
    "CLOSED",
    "DC",
    "DIRECTION",
    "DR",
    "EXHAUSTED",
    "FLAG_BITS",
    "FLAG_MASK",
    "FOUND",
    "NO_BOUNDS",
    "ROOT",
    "STOPPED",
    "Target",
    "Workspace",
    "bound_at",
    "cell_target",
    "point_target",
    "resume",
    "run",
    "seed_roots",
    "settled",
    "trace",
    "trace_ids",
]


class Workspace:
    """Scratch arrays for searches on a grid of ``n`` cells (12 bytes a cell, lazily paged).

    ``state[v]`` packs the generation that last touched cell ``v`` and its flag (the
    direction of the step from its parent, or :data:`ROOT`; plus :data:`CLOSED`);
    ``g`` (cost to the root) and the flag are valid only when that generation is the
    current one. ``visited[:nvis]`` lists those cells.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        # One slot past the cells: a target point (:func:`point_target`).
        self.g = np.empty(n + 1, dtype=np.float64)
        self.state = np.zeros(n + 1, dtype=np.uint32)
        self.hkey = np.empty(4096, dtype=np.float64)
        self.hnode = np.empty(4096, dtype=np.int32)
        self.size = 0
        self.visited = np.empty(4096, dtype=np.int64)
        self.nvis = 0
        self.gen = 0
        self._moves_parent: np.ndarray | None = None

    @property
    def nbytes(self) -> int:
        arrays = (self.g, self.state, self.hkey, self.hnode, self.visited)
        extra = self._moves_parent.nbytes if self._moves_parent is not None else 0
        return int(sum(a.nbytes for a in arrays) + extra)

    @property
    def moves_parent(self) -> np.ndarray:
        """The move into each cell of a 16-move search (:func:`~.knight.astar_moves`),
        which its ``state`` flag has no room for; made on first use (1 byte a cell)."""
        if self._moves_parent is None:
            self._moves_parent = np.empty(self.n, dtype=np.int8)
        return self._moves_parent

    def begin(self) -> int:
        """Start a new search generation (clears the states once every 134 million)."""
        self.gen += 1
        if self.gen >= GEN_LIMIT:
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


@dataclass(frozen=True, eq=False)
class Target:
    """What a search runs to: ``node`` settles last (a cell id, or the point slot ``n`` of
    a :class:`Workspace` of ``n`` cells), ``aim`` is the cell the heuristic aims at.

    A target *point* is reached from its entry cells ``ent_ids`` at costs ``ent_cost``
    (:func:`point_target`); its bounds are those toward ``aim`` shifted down by ``hoff``
    (octile) and ``dk`` (per landmark), which keeps them consistent.
    """

    node: int
    aim: int
    hoff: float = 0.0
    dk: np.ndarray = field(default_factory=lambda: np.zeros(1))
    ent_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    ent_cost: np.ndarray = field(default_factory=lambda: np.zeros(0))


def cell_target(cell_id: int) -> Target:
    """The target cell ``cell_id`` (the search ends when it settles)."""
    return Target(int(cell_id), int(cell_id))


def point_target(
    n: int,
    aim: int,
    ent_ids: np.ndarray,
    ent_cost: np.ndarray,
    sampling: tuple[float, float],
    hscale: float,
    bounds: tuple = NO_BOUNDS,
) -> Target:
    """A target point in cell ``aim``, joined to the graph at ``ent_ids`` (costs
    ``ent_cost``), as the slot ``n`` past the cells.

    Consistency of the bounds toward the point. Octile: a path from ``v`` to the point
    ends with an entry ``e`` and the segment ``e -> P``; so its cost is at least
    ``m * (octile(v, e) + |e P|)`` (``m`` the smallest slowness, octile a metric no
    longer than any king's path). ``|e P| >= |e a| - |a P| >= octile(e, a) - diag / 2``
    (``P`` lies in ``a``'s cell, at most half a diagonal from its centre ``a``), so the
    cost is at least ``m * (octile(v, a) - diag / 2)``. That bound minus a constant is
    consistent on every grid step, and on the step ``e -> P`` it is at most
    ``m * |e P|`` (by the same inequality), no more than the segment's cost. Landmarks:
    ``|F(a) - F(v)| <= |F(a) - F(e)| + d(v, e)``, so ``d(v, e) + seg(e, P) >=
    |F(a) - F(v)| - delta`` with ``delta = max_e (|F(a) - F(e)| - seg(e, P))``; the
    shifted bound is consistent on grid steps, and at an entry it is at most
    ``seg(e, P)``. Flooring at 0 and taking the maximum keep consistency.
    """
    ent_ids = np.ascontiguousarray(ent_ids, dtype=np.int64)
    ent_cost = np.ascontiguousarray(ent_cost, dtype=np.float64)
    diag = float(np.hypot(sampling[0], sampling[1]))
    dk = landmark_shift(bounds, aim, ent_ids, ent_cost)
    return Target(int(n), int(aim), hscale * diag / 2.0, dk, ent_ids, ent_cost)


def bound_at(
    target: Target,
    ids: np.ndarray,
    cols: int,
    sampling: tuple[float, float],
    hscale: float,
    bounds: tuple = NO_BOUNDS,
) -> np.ndarray:
    """The heuristic of a search toward ``target`` at the cells ``ids`` (as the kernel
    computes it): what a saved search's frontier proves about cells it did not settle."""
    ids = np.asarray(ids, dtype=np.int64)
    ar, ac = divmod(int(target.aim), cols)
    dy = np.abs(ids // cols - ar).astype(np.float64)
    dx = np.abs(ids % cols - ac).astype(np.float64)
    hy, hx = sampling[0] * hscale, sampling[1] * hscale
    hd = float(np.hypot(sampling[0], sampling[1])) * hscale
    h = np.where(dy < dx, dy * hd + (dx - dy) * hx, dx * hd + (dy - dx) * hy) - target.hoff
    tables, row_of = bounds
    if tables.shape[0] > 0:
        arow = target.aim if row_of.size == 0 else row_of[target.aim]
        rows = ids if row_of.size == 0 else row_of[ids]
        if arow >= 0:
            ta = tables[arow].astype(np.float64)
            f = tables[np.maximum(rows, 0)].astype(np.float64)
            with np.errstate(invalid="ignore"):
                d = np.abs(ta[None, :] - f) - target.dk[None, : ta.size]
            ok = np.isfinite(f) & np.isfinite(ta)[None, :] & np.isfinite(target.dk[: ta.size])
            d = np.where(ok & (rows >= 0)[:, None], d, -np.inf)
            h = np.maximum(h, d.max(axis=1))
    return np.maximum(h, 0.0)


def _target(target) -> Target:
    return target if isinstance(target, Target) else cell_target(int(target))


def seed_roots(
    ws: Workspace,
    roots: np.ndarray,
    target,
    cols: int,
    res_y: float,
    res_x: float,
    hscale: float,
    bounds: tuple = NO_BOUNDS,
    g0: np.ndarray | None = None,
) -> None:
    """Start a fresh generation with the roots in the queue (at costs ``g0``, default 0).

    ``target`` is a cell id or a :class:`Target`; ``bounds`` is ``(tables, row_of)`` of
    landmark potentials (:attr:`~service.engine.landmarks.Landmarks.bounds`), or
    :data:`NO_BOUNDS`.
    """
    ws.begin()
    t = _target(target)
    tables, row_of = bounds
    roots = np.ascontiguousarray(roots, dtype=np.int64)
    g0 = np.zeros(roots.size) if g0 is None else np.ascontiguousarray(g0, dtype=np.float64)
    ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = kernel.seed(
        roots,
        g0,
        t.node,
        t.aim,
        t.hoff,
        t.dk,
        cols,
        res_y,
        res_x,
        hscale,
        tables,
        row_of,
        ws.g,
        ws.state,
        ws.gen,
        ws.hkey,
        ws.hnode,
        ws.visited,
    )


def resume(
    ws: Workspace,
    ids: np.ndarray,
    g: np.ndarray,
    flag: np.ndarray,
    target,
    cols: int,
    res_y: float,
    res_x: float,
    hscale: float,
    bounds: tuple = NO_BOUNDS,
) -> None:
    """Restore a saved search (from :meth:`Workspace.saved`) toward a new target."""
    ws.begin()
    t = _target(target)
    tables, row_of = bounds
    ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = kernel.restore(
        ids,
        g,
        flag,
        t.node,
        t.aim,
        t.hoff,
        t.dk,
        t.ent_ids,
        t.ent_cost,
        cols,
        res_y,
        res_x,
        hscale,
        tables,
        row_of,
        ws.g,
        ws.state,
        ws.gen,
        ws.hkey,
        ws.hnode,
        ws.visited,
    )


def run(
    ws: Workspace,
    codes: np.ndarray,
    lut: np.ndarray,
    target,
    window: tuple[int, int, int, int],
    open_sides: tuple[bool, bool, bool, bool],
    res_y: float,
    res_x: float,
    corner_cutting: bool,
    hscale: float,
    bounds: tuple = NO_BOUNDS,
    budget: int = 0,
    stop_key: float = np.inf,
    stop_after: int = 0,
) -> tuple[int, float, int]:
    """Continue the search until ``target`` settles; ``(status, cost, cells expanded)``.

    ``status`` is :data:`FOUND`, :data:`EXHAUSTED` (the target, if any, is unreachable
    inside the window), :data:`BORDER` (a cell on an open side of the window settled
    first: the window may be too small to prove the path optimal) or :data:`BUDGET`
    (more than ``budget`` cells expanded, when ``budget > 0``: the search is abandoned).
    With ``stop_key`` or ``stop_after`` it may also stop cleanly as :data:`STOPPED` (the
    queue's least key went past ``stop_key``, or ``stop_after`` cells were expanded;
    ``cost`` is then that least key: see :func:`.astar_kernel.expand`).
    """
    r0, r1, c0, c1 = window
    top, bottom, left, right = open_sides
    tables, row_of = bounds
    t = _target(target)
    status, cost, expanded, ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = kernel.expand(
        codes,
        lut,
        t.node,
        t.aim,
        t.hoff,
        t.dk,
        t.ent_ids,
        t.ent_cost,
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
        ws.g,
        ws.state,
        ws.gen,
        ws.hkey,
        ws.hnode,
        ws.size,
        ws.visited,
        ws.nvis,
        int(budget),
        float(stop_key),
        int(stop_after),
    )
    return int(status), float(cost), int(expanded)


def settled(ws: Workspace, ids: np.ndarray) -> np.ndarray:
    """Which of the cells ``ids`` the current search has settled."""
    st = ws.state[np.asarray(ids, dtype=np.int64)]
    return ((st >> FLAG_BITS) == ws.gen) & ((st & CLOSED) != 0)


def trace(ws: Workspace, start: int, cols: int) -> np.ndarray:
    """The path of cells ``(n, 2)`` from ``start`` along the search tree to its root."""
    ids = trace_ids(ws, start, cols)
    return np.column_stack((ids // cols, ids % cols))


def trace_ids(ws: Workspace, start: int, cols: int) -> np.ndarray:
    """The flat ids of the path from ``start`` along the search tree to its root."""
    return kernel.trace_path(ws.state, start, cols)
