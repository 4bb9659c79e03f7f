"""Reuse across time steps: search trees rooted at a destination, in a byte-bounded LRU.

A search runs from the destination toward the unit (:mod:`.astar`), and with a
consistent heuristic every cell it *settles* has its exact cost to the destination and
a parent pointing one step toward it. So when the same unit (or any other) asks again
for that destination from a settled cell, the answer is read off the tree: exact, and
as fast as walking the path. From an unsettled cell the saved search is *resumed*:
settled cells stay settled, queued cells are re-keyed for the new start, and the
search goes on until the new start settles (A*'s invariant does not depend on the
heuristic, so this is exact too), growing the tree lazily.

A tree too large for the cache's per-entry share keeps only its path cells (each with
its exact cost): still a hit for starts on the path (a unit walking its route), but
not resumable.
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


@dataclass(frozen=True, eq=False)
class SearchTree:
    """A finished search rooted at ``root``: its cells (sorted ids), costs and flags."""

    root: int
    ids: np.ndarray
    g: np.ndarray
    flag: np.ndarray
    resumable: bool = True

    @property
    def nbytes(self) -> int:
        return int(self.ids.size * CELL_BYTES)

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

    def path_only(self, path_ids: np.ndarray) -> SearchTree:
        """The same tree cut down to the cells of one path (not resumable)."""
        index = np.searchsorted(self.ids, path_ids)
        order = np.argsort(path_ids)
        keep = index[order]
        return SearchTree(self.root, self.ids[keep], self.g[keep], self.flag[keep],
                          resumable=False)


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
    """Search trees by key (destination cell, mode), least recently used evicted first.

    ``max_bytes`` bounds the sum of the trees' sizes; a tree larger than
    ``max_bytes / 4`` is cut to its path before it is stored. Thread-safe.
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
            while self.bytes > self.max_bytes:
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
                "entries": len(self._trees), "bytes": self.bytes,
                "max_bytes": self.max_bytes, "hits": self.hits, "misses": self.misses,
                "resumed": self.resumed, "evictions": self.evictions,
            }
