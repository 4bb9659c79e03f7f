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

import numba
import numpy as np

from service.engine.astar import CLOSED, DC, DIRECTION, DR, ROOT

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
    #: heuristic, :func:`frontier_bound`); ``None``: no bound.
    bound: Callable[[np.ndarray], np.ndarray] | None = None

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
        tree settled every entry of the start.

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
                return _walk(self.ids, self.flag, int(self.ids[i]), cols), float(self.g[i])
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
            low = self.bound(ent[~settled]) + ends.start_cost[~settled]
            if not (low >= best * (1 + 1e-12) + 1e-12).all():
                return None
        if ends.direct <= best:
            return np.zeros(0, dtype=np.int64), float(ends.direct)
        if not np.isfinite(best):
            return None
        k = self._on_path(int(ent[i]))
        if k >= 0:
            return self.path_ids[k:], best
        return _walk(self.ids, self.flag, int(ent[i]), cols), best

    def _on_path(self, cell_id: int) -> int:
        """Where ``cell_id`` is on the saved path (``-1`` if it is not): looked for just
        after the last hit first, where a unit walking the path will be."""
        k = _find_on_path(self.path_ids, self._hint, cell_id)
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
        ids = _walk(self.ids, self.flag, int(self.ids[index]), cols)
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


def frontier_bound(frontier: float, heuristic):
    """``bound(ids)`` for :attr:`SearchTree.bound`: ``frontier - heuristic(ids)``.

    When an A* search with a consistent heuristic ``h`` stops at key ``C``, every open
    cell ``w`` has ``g(w) + h(w) >= C``; a cell ``v`` it did not settle is reached from
    the roots through a first open cell ``w`` with its exact ``g``, so its cost is at
    least ``g(w) + d(w, v) >= g(w) + h(w) - h(v) >= C - h(v)``.
    """
    return lambda ids: frontier - heuristic(ids)


@numba.njit(cache=True, nogil=True)
def _find_on_path(path_ids, hint, cell_id):  # pragma: no cover - compiled
    """The first ``k`` with ``path_ids[k] == cell_id`` in the 256 after ``hint``, else in
    the whole path, else ``-1`` (two NumPy scans cost microseconds; this, a few loads)."""
    n = path_ids.size
    for k in range(hint, min(hint + 256, n)):
        if path_ids[k] == cell_id:
            return k
    for k in range(n):
        if path_ids[k] == cell_id:
            return k
    return -1


@numba.njit(cache=True, nogil=True)
def _walk(ids, flag, start, cols):  # pragma: no cover - compiled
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
