"""Reuse across time steps: search trees rooted at a destination, in a byte-bounded LRU.

A search runs from the destination toward the unit (:mod:`.astar`), and with a
consistent heuristic every cell it *settles* has its exact cost to the destination and
a parent pointing one step toward it. So when the same unit (or any other) asks again
for that destination from a settled cell, the answer is read off the tree: exact, and
as fast as walking the path. From an unsettled cell the saved search is *resumed*:
settled cells stay settled, queued cells are re-keyed for the new start, and the
search goes on until the new start settles (A*'s invariant does not depend on the
heuristic, so this is exact too), growing the tree lazily.

Each tree also keeps the path of the search that made it, as cells: a unit walking that
route finds its start on it, and its answer is a slice of that path (no walking at all).
A tree too large for the cache's per-entry share keeps only that path (each cell with
its exact cost): still a hit for starts on the path, but not resumable.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from service.engine import reuse_kernel as kernel
from service.engine.astar import CLOSED, NO_BOUNDS, Target, bound_at

#: Bytes a saved cell takes: id (int64), cost (float64), flag (int8).
CELL_BYTES = 17
#: Bytes a cell of the saved path takes: id, row and col (int64), cost (float64).
PATH_BYTES = 32


@dataclass(eq=False)
class SearchTree:
    """A finished search rooted at ``root``: its cells (sorted ids), costs and flags, and
    the path it was made for (``path_ids`` and ``path_cells`` start to root, and each
    one's cost to the root)."""

    root: object
    ids: np.ndarray
    g: np.ndarray
    flag: np.ndarray
    path_ids: np.ndarray
    path_cells: np.ndarray
    path_cost: np.ndarray
    resumable: bool = True
    _hint: int = 0
    #: For a resumable tree: ``bound(ids)`` gives a lower bound of the cost to the root of
    #: each cell the tree did not settle (the frontier's key minus the last search's
    #: heuristic, :class:`FrontierBound`); ``None``: no bound.
    bound: FrontierBound | Callable[[np.ndarray], np.ndarray] | None = None

    @property
    def nbytes(self) -> int:
        return int(self.ids.size * CELL_BYTES + self.path_ids.size * PATH_BYTES)

    def lookup(self, cell_id: int, cols: int) -> tuple[np.ndarray, float] | None:
        """The exact path ``(n, 2)`` from ``cell_id`` to the root and its cost, or ``None``
        if the tree did not settle that cell."""
        k = self._on_path(cell_id)
        if k >= 0:
            return self.path_cells[k:], float(self.path_cost[k])
        i = self.settled_index(cell_id)
        return None if i < 0 else self.path_from(i, cols)

    def lookup_point(self, ends, cols: int) -> tuple[np.ndarray, float] | None:
        """The exact path from the start point of ``ends`` (:class:`~.points.Ends`, its
        destination this tree's root) as ``(chain ids, cost)``, or ``None`` unless the
        tree settled every entry of the start (or its frontier bounds the rest).

        One compiled call (:func:`.reuse_kernel.lookup`); the NumPy reference is
        :meth:`lookup_point_reference`.
        """
        arrays = self.lookup_arrays()
        if arrays is None:
            return self.lookup_point_reference(ends, cols)
        a = ends.start_cell
        centre = -1
        if ends.direct == np.inf and ends.start == (float(a[0]), float(a[1])):
            centre = a[0] * cols + a[1]
        kind, cost, chain, k = kernel.lookup(
            centre, ends.start_ids, ends.start_cost, ends.direct, cols, *arrays
        )
        if kind == kernel.MISS:
            return None
        self.note_hint(k)
        return chain, float(cost)

    def lookup_arrays(self) -> tuple | None:
        """What :func:`.reuse_kernel.lookup` reads of this tree (its arrays and frontier
        bound), in its order; ``None`` when the bound is not a :class:`FrontierBound`
        (then only the reference answers)."""
        bound = self.bound
        if bound is not None and not isinstance(bound, FrontierBound):
            return None
        b = bound if bound is not None and self.resumable else NO_FRONTIER
        return (
            self.ids,
            self.g,
            self.flag,
            self.path_ids,
            self.path_cost,
            self._hint,
            b is not NO_FRONTIER,
            b.frontier,
            b.aim,
            b.hoff,
            b.dk,
            b.res_y,
            b.res_x,
            b.hscale,
            b.tables,
            b.row_of,
        )

    def note_hint(self, k: int) -> None:
        """Remember where on the saved path the last answer began (``k`` < 0: off it)."""
        if k >= 0:
            self._hint = k

    def lookup_point_reference(self, ends, cols: int) -> tuple[np.ndarray, float] | None:
        """:meth:`lookup_point` in NumPy, step by step (the reference the tests hold it to).

        With all entries settled the least cost is the least ``g(e) + seg(e, P)``; the
        direct segment (an empty chain) wins when it is no dearer.
        """
        a = ends.start_cell
        if ends.start == (float(a[0]), float(a[1])) and ends.direct == np.inf:
            # A start at a centre costs what that centre does: one settled cell answers.
            k = self._on_path(a[0] * cols + a[1])
            if k >= 0:
                return self.path_ids[k:], float(self.path_cost[k])
            i = self.settled_index(a[0] * cols + a[1])
            if i >= 0:
                chain = kernel.walk_to_root(self.ids, self.flag, int(self.ids[i]), cols)
                return chain, float(self.g[i])
        ent = ends.start_ids
        if ent.size == 0:
            return None
        at = np.minimum(np.searchsorted(self.ids, ent), self.ids.size - 1)
        settled = (self.ids[at] == ent) & ((self.flag[at] & CLOSED) != 0)
        total = np.where(settled, self.g[at] + ends.start_cost, np.inf)
        i = int(np.argmin(total))
        best = float(total[i])
        if not settled.all():
            # Entries the tree did not settle cost at least the frontier's bound: the
            # answer is exact if even that is no cheaper than the best settled one.
            if self.bound is None or not self.resumable:
                return None
            bound = self.bound
            low = (bound.reference if isinstance(bound, FrontierBound) else bound)(
                ent[~settled]
            ) + ends.start_cost[~settled]
            if not (low >= best * (1 + 1e-12) + 1e-12).all():
                return None
        if ends.direct <= best and np.isfinite(ends.direct):
            return np.zeros(0, dtype=np.int64), float(ends.direct)
        if not np.isfinite(best):
            return None
        k = self._on_path(int(ent[i]))
        if k >= 0:
            return self.path_ids[k:], best
        return kernel.walk_to_root(self.ids, self.flag, int(ent[i]), cols), best

    def _on_path(self, cell_id: int) -> int:
        """Where ``cell_id`` is on the saved path (``-1`` if it is not): looked for just
        after the last hit first, where a unit walking the path will be."""
        k = kernel.find_on_path(self.path_ids, self._hint, cell_id)
        if k >= 0:
            self._hint = k
        return k

    def settled_index(self, cell_id: int) -> int:
        """Index of ``cell_id`` if the tree settled it, else ``-1``."""
        i = int(np.searchsorted(self.ids, cell_id))
        if i < self.ids.size and self.ids[i] == cell_id and self.flag[i] & CLOSED:
            return i
        return -1

    def path_from(self, index: int, cols: int) -> tuple[np.ndarray, float]:
        """The exact least-cost path ``(n, 2)`` from the settled cell at ``index`` to the
        root, and its cost."""
        ids = kernel.walk_to_root(self.ids, self.flag, int(self.ids[index]), cols)
        return np.column_stack((ids // cols, ids % cols)), float(self.g[index])

    def path_only(self) -> SearchTree:  # (a cut tree keeps no bound: not resumable)
        """The same tree cut down to the cells of its path (not resumable)."""
        keep = np.searchsorted(self.ids, np.sort(self.path_ids))
        return SearchTree(
            self.root,
            self.ids[keep],
            self.g[keep],
            self.flag[keep],
            self.path_ids,
            self.path_cells,
            self.path_cost,
            resumable=False,
        )


def polyline(ends, chain_ids: np.ndarray, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`.points.polyline` (its reference), compiled: ``(points, cells)`` of the path
    ``[P, centres of the chain, Q]`` from the :class:`~.points.Ends` of a lookup."""
    (pr, pc), (qr, qc) = ends.start, ends.dest
    (ar, ac), (br, bc) = ends.start_cell, ends.dest_cell
    return kernel.polyline(pr, pc, qr, qc, ar, ac, br, bc, chain_ids, cols)


@dataclass(frozen=True, eq=False)
class FrontierBound:
    """What a saved search's frontier proves about the cells it did not settle:
    ``bound(ids) = frontier - h(ids)``, ``h`` the heuristic of that search toward its
    target point (in cell ``aim``, shifted by ``hoff`` and ``dk``; :mod:`.astar`).

    When an A* search with a consistent heuristic ``h`` stops at key ``C``, every open
    cell ``w`` has ``g(w) + h(w) >= C``; a cell ``v`` it did not settle is reached from
    the roots through a first open cell ``w`` with its exact ``g``, so its cost is at
    least ``g(w) + d(w, v) >= g(w) + h(w) - h(v) >= C - h(v)``.
    """

    frontier: float
    aim: int
    hoff: float
    dk: np.ndarray
    res_y: float
    res_x: float
    hscale: float
    tables: np.ndarray
    row_of: np.ndarray
    cols: int

    @classmethod
    def of(cls, frontier: float, target: Target, cols: int, sampling, hscale, bounds):
        tables, row_of = bounds
        return cls(
            float(frontier),
            int(target.aim),
            float(target.hoff),
            np.ascontiguousarray(target.dk, dtype=np.float64),
            float(sampling[0]),
            float(sampling[1]),
            float(hscale),
            tables,
            row_of,
            int(cols),
        )

    def __call__(self, ids: np.ndarray) -> np.ndarray:
        """The bound at ``ids`` (compiled, :func:`.reuse_kernel.frontier_low`)."""
        return kernel.frontier_low(
            self.frontier,
            self.aim,
            self.hoff,
            self.dk,
            np.ascontiguousarray(ids, dtype=np.int64),
            self.cols,
            self.res_y,
            self.res_x,
            self.hscale,
            self.tables,
            self.row_of,
        )

    def reference(self, ids: np.ndarray) -> np.ndarray:
        """The same in NumPy: ``frontier - astar.bound_at`` (the tests' reference)."""
        target = Target(-1, self.aim, self.hoff, self.dk, np.zeros(0, np.int64), np.zeros(0))
        sampling = (self.res_y, self.res_x)
        bounds = (self.tables, self.row_of)
        return self.frontier - bound_at(target, ids, self.cols, sampling, self.hscale, bounds)


#: No bound: what :meth:`SearchTree.lookup_point` passes for a tree without one.
NO_FRONTIER = FrontierBound(
    np.inf, 0, 0.0, np.zeros(1), 1.0, 1.0, 1.0, NO_BOUNDS[0], NO_BOUNDS[1], 1
)


class TreeCache:
    """Search trees by key (destination cell, mode), least recently used shed first.

    ``max_bytes`` bounds the sum of the trees' sizes; a tree larger than
    ``max_bytes / 4`` is cut to its path before it is stored. Over budget, the least
    recently used whole trees are first cut to their paths (a hundredth of the bytes,
    still exact for units walking them), and only then are trees dropped. Thread-safe.
    """

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = int(max_bytes)
        self._trees: OrderedDict[tuple, SearchTree] = OrderedDict()
        self._lock = threading.Lock()
        self.bytes = 0
        self.hits = 0
        self.misses = 0
        self.resumed = 0
        self.evictions = 0
        self.demotions = 0

    @property
    def entry_limit(self) -> int:
        return self.max_bytes // 4

    def get(self, key: tuple) -> SearchTree | None:
        with self._lock:
            tree = self._trees.get(key)
            if tree is not None:
                self._trees.move_to_end(key)
            return tree

    def count(self, hit: bool, resumed: bool = False) -> None:
        with self._lock:
            if hit:
                self.hits += 1
            else:
                self.misses += 1
                self.resumed += int(resumed)

    def put(self, key: tuple, tree: SearchTree) -> None:
        if tree.nbytes > self.max_bytes:
            return
        with self._lock:
            old = self._trees.pop(key, None)
            if old is not None:
                self.bytes -= old.nbytes
            self._trees[key] = tree
            self.bytes += tree.nbytes
            if self.bytes > self.max_bytes:
                self._shed()

    def _shed(self) -> None:
        for old_key in list(self._trees):  # least recently used first
            if self.bytes <= self.max_bytes:
                return
            old = self._trees[old_key]
            if old.resumable:
                cut = old.path_only()
                self._trees[old_key] = cut
                self.bytes += cut.nbytes - old.nbytes
                self.demotions += 1
        while self.bytes > self.max_bytes and self._trees:
            _, dropped = self._trees.popitem(last=False)
            self.bytes -= dropped.nbytes
            self.evictions += 1

    def clear(self) -> None:
        with self._lock:
            self._trees.clear()
            self.bytes = 0

    def stats(self) -> dict:
        with self._lock:
            return {
                "entries": len(self._trees),
                "bytes": self.bytes,
                "max_bytes": self.max_bytes,
                "hits": self.hits,
                "misses": self.misses,
                "resumed": self.resumed,
                "demotions": self.demotions,
                "evictions": self.evictions,
            }
