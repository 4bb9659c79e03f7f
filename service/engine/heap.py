"""The 4-ary min-heap every compiled search kernel shares (keys float64, nodes int32).

A heap is two arrays, ``key`` and ``node``, and a size the caller keeps. Entries are
never decreased in place: an improved node is pushed again and stale entries are
skipped when popped (lazy deletion), which avoids the random writes of a position
table. Everything here is compiled, for use from other numba kernels.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, inline="always")
def push(key, node, size, value, v):  # pragma: no cover - compiled
    """Add ``(value, v)`` as entry number ``size`` and sift it up (room must exist)."""
    i = size
    while i > 0:
        p = (i - 1) >> 2
        if key[p] <= value:
            break
        key[i] = key[p]
        node[i] = node[p]
        i = p
    key[i] = value
    node[i] = v


@numba.njit(cache=True, nogil=True, inline="always")
def sift_down(key, node, size, value, v):  # pragma: no cover - compiled
    """Place ``(value, v)`` (the old last entry) from the root down."""
    i = 0
    while True:
        c = 4 * i + 1
        if c >= size:
            break
        best = c
        bk = key[c]
        end = min(c + 4, size)
        for j in range(c + 1, end):
            if key[j] < bk:
                bk = key[j]
                best = j
        if bk >= value:
            break
        key[i] = bk
        node[i] = node[best]
        i = best
    key[i] = value
    node[i] = v


@numba.njit(cache=True, nogil=True, inline="always")
def pop(key, node, size):  # pragma: no cover - compiled
    """``(node, key, new size)`` of the smallest entry, removed."""
    u = node[0]
    k = key[0]
    size -= 1
    if size > 0:
        sift_down(key, node, size, key[size], node[size])
    return u, k, size


@numba.njit(cache=True, nogil=True)
def grow(a, need):  # pragma: no cover - compiled
    """``a``, or a copy at least twice as long when it holds fewer than ``need`` items."""
    if need <= a.size:
        return a
    b = np.empty(max(need, 2 * a.size), dtype=a.dtype)
    b[: a.size] = a
    return b


@numba.njit(cache=True, nogil=True)
def room(key, node, need):  # pragma: no cover - compiled
    """The heap arrays, grown to hold at least ``need`` entries."""
    return grow(key, need), grow(node, need)
