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

    root: int
    ids: np.ndarray
    g: np.ndarray
    flag: np.ndarray
    path_ids: np.ndarray
    path_cells: np.ndarray
    path_cost: np.ndarray
    resumable: bool = True
    _hint: int = 0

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

    def path_only(self) -> SearchTree:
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
