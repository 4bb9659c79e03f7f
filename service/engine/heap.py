"""The 4-ary heap of :mod:`.astar` for the kernels that keep their own arrays."""

from __future__ import annotations

import numba

from service.engine.astar import _grow, _sift_down


@numba.njit(cache=True, nogil=True, inline="always")
def pop(hkey, hnode, size):  # pragma: no cover - compiled
    """``(node, key, new size)`` of the smallest entry, removed."""
    u = hnode[0]
    key = hkey[0]
    size -= 1
    if size > 0:
        _sift_down(hkey, hnode, size, hkey[size], hnode[size])
    return u, key, size


@numba.njit(cache=True, nogil=True)
def room(hkey, hnode, need):  # pragma: no cover - compiled
    """The heap arrays, grown to hold at least ``need`` entries."""
    return _grow(hkey, need), _grow(hnode, need)
