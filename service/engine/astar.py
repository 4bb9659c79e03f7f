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
)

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
    "Workspace",
    "resume",
    "run",
    "seed_roots",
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


def seed_roots(
    ws: Workspace,
    roots: np.ndarray,
    target: int,
    cols: int,
    res_y: float,
    res_x: float,
    hscale: float,
    bounds: tuple = NO_BOUNDS,
) -> None:
    """Start a fresh generation with the roots (cost 0) in the queue.

    ``bounds`` is ``(tables, row_of)`` of landmark potentials
    (:attr:`~service.engine.landmarks.Landmarks.bounds`), or :data:`NO_BOUNDS`.
    """
    ws.begin()
    tables, row_of = bounds
    ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = kernel.seed(
        roots,
        target,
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
    target: int,
    cols: int,
    res_y: float,
    res_x: float,
    hscale: float,
    bounds: tuple = NO_BOUNDS,
) -> None:
    """Restore a saved search (from :meth:`Workspace.saved`) toward a new target."""
    ws.begin()
    tables, row_of = bounds
    ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = kernel.restore(
        ids,
        g,
        flag,
        target,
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
    target: int,
    window: tuple[int, int, int, int],
    open_sides: tuple[bool, bool, bool, bool],
    res_y: float,
    res_x: float,
    corner_cutting: bool,
    hscale: float,
    bounds: tuple = NO_BOUNDS,
    budget: int = 0,
) -> tuple[int, float, int]:
    """Continue the search until ``target`` settles; ``(status, cost, cells expanded)``.

    ``status`` is :data:`FOUND`, :data:`EXHAUSTED` (the target, if any, is unreachable
    inside the window), :data:`BORDER` (a cell on an open side of the window settled
    first: the window may be too small to prove the path optimal) or :data:`BUDGET`
    (more than ``budget`` cells expanded, when ``budget > 0``: the search is abandoned).
    """
    r0, r1, c0, c1 = window
    top, bottom, left, right = open_sides
    tables, row_of = bounds
    status, cost, expanded, ws.hkey, ws.hnode, ws.visited, ws.size, ws.nvis = kernel.expand(
        codes,
        lut,
        target,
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
    )
    return int(status), float(cost), int(expanded)


def trace(ws: Workspace, start: int, cols: int) -> np.ndarray:
    """The path of cells ``(n, 2)`` from ``start`` along the search tree to its root."""
    ids = trace_ids(ws, start, cols)
    return np.column_stack((ids // cols, ids % cols))


def trace_ids(ws: Workspace, start: int, cols: int) -> np.ndarray:
    """The flat ids of the path from ``start`` along the search tree to its root."""
    return kernel.trace_path(ws.state, start, cols)
