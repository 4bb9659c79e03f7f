"""Things derived from one raster that requests reuse: least recently used out first.

An objective's weighted grid, its viewshed and the router that keeps its search trees
cost tens of milliseconds to make on a few million cells; a simulator asks for the same
objective every time step. Each raster (a scenario is a raster of its own) holds one
:class:`DerivedCache`, so what was derived from one never answers for another, and it
goes with its raster on a reload.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

MIB = 1024 * 1024


class DerivedCache:
    """At most ``max_items`` values, ``max_bytes`` counted as their makers say."""

    def __init__(self, max_items: int = 4, max_bytes: int = 512 * MIB) -> None:
        self.max_items = max_items
        self.max_bytes = max_bytes
        self._items: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = self.misses = 0

    def get(self, key: Hashable, make: Callable[[], tuple[Any, int]]) -> Any:
        """The value for ``key``, made by ``make() -> (value, bytes)`` when absent (made
        outside the lock: two requests may both make it; one is kept)."""
        with self._lock:
            held = self._items.get(key)
            if held is not None:
                self._items.move_to_end(key)
                self.hits += 1
                return held[0]
            self.misses += 1
        value, size = make()
        with self._lock:
            if key not in self._items:
                self._items[key] = (value, int(size))
            self._items.move_to_end(key)
            while len(self._items) > 1 and (
                len(self._items) > self.max_items or self.nbytes > self.max_bytes
            ):
                self._items.popitem(last=False)
            return self._items[key][0]

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    @property
    def nbytes(self) -> int:
        return sum(size for _, size in self._items.values())

    def __len__(self) -> int:
        return len(self._items)
