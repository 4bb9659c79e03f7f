"""Where landmarks go: the rim of each region, or farthest-first (:mod:`.landmarks`).

Landmark ids are flat cell ids, one column a region: ``roots[slot, region]``. The
choice only changes how tight the bounds are, never whether they are exact.
"""

from __future__ import annotations

import numba
import numpy as np


def choose_landmarks(labels: np.ndarray, count: int, min_region: int) -> np.ndarray:
    """Flat ids ``(count, regions)``: landmarks on the rim of each large region.

    Around each region's centroid the plane is cut into ``count`` equal angular
    sectors; a sector's landmark is the region's cell in it farthest from the
    centroid (so a square gets its corners and points on each side). ``labels`` are
    8-connected region labels (0 = NO-GO); regions smaller than ``min_region`` cells
    get no landmarks (the octile bound serves them).
    """
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    big = np.flatnonzero(sizes >= max(min_region, 1))
    rows, cols = labels.shape
    if big.size == 0 or count < 1:
        return np.zeros((count, 0), dtype=np.int64)
    slot = np.full(sizes.size, -1, dtype=np.int64)
    slot[big] = np.arange(big.size)
    return _rim_cells(labels, slot, big.size, count).T.copy()


@numba.njit(cache=True, nogil=True)
def _rim_cells(labels, slot, m, count):  # pragma: no cover - compiled
    """Per region and sector, the cell farthest from the region's centroid."""
    rows, cols = labels.shape
    centre_r = np.zeros(m)
    centre_c = np.zeros(m)
    size = np.zeros(m)
    for r in range(rows):
        for c in range(cols):
            i = slot[labels[r, c]]
            if i >= 0:
                centre_r[i] += r
                centre_c[i] += c
                size[i] += 1
    centre_r /= size
    centre_c /= size
    best = np.full((m, count), -1.0)
    cell = np.full((m, count), -1, dtype=np.int64)
    far = np.full(m, -1.0)
    far_cell = np.zeros(m, dtype=np.int64)
    for r in range(rows):
        for c in range(cols):
            i = slot[labels[r, c]]
            if i < 0:
                continue
            dr = r - centre_r[i]
            dc = c - centre_c[i]
            d = dr * dr + dc * dc
            j = int(np.floor((np.arctan2(-dr, dc) / (2 * np.pi) + 0.5 / count) * count)) % count
            if d > best[i, j]:
                best[i, j] = d
                cell[i, j] = r * cols + c
            if d > far[i]:
                far[i] = d
                far_cell[i] = r * cols + c
    for i in range(m):
        for j in range(count):
            if cell[i, j] < 0:  # an empty sector (a thin region)
                cell[i, j] = far_cell[i]
    return cell


def region_slots(labels: np.ndarray, min_region: int) -> np.ndarray:
    """Region label -> its column in the landmark roots (``-1``: too small for any)."""
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    big = np.flatnonzero(sizes >= max(min_region, 1))
    slot = np.full(sizes.size, -1, dtype=np.int64)
    slot[big] = np.arange(big.size)
    return slot


@numba.njit(cache=True, nogil=True)
def farthest_cells(labels, slot, m, nearest):  # pragma: no cover - compiled
    """Per region, the cell with the largest ``nearest`` (its cost to the landmarks so
    far); the first such cell in raster order on ties."""
    best = np.full(m, -1.0)
    cell = np.zeros(m, dtype=np.int64)
    for v in range(labels.size):
        i = slot[labels[v]]
        if i >= 0 and nearest[v] > best[i]:
            best[i] = nearest[v]
            cell[i] = v
    return cell


@numba.njit(cache=True, nogil=True)
def paired_cells(
    labels, slot, nearest, pending, tables, used, row_of, cols, floor
):  # pragma: no cover
    """Per region, the cell farthest from the landmarks so far *and* from ``pending``
    (``(p, regions)``: that region's next landmarks, whose distances are not known yet):
    the largest ``min(nearest, lb)``, ``lb`` the least over the pending ones of a lower
    bound of the cost to each: the largest of its landmark bounds ``|F(e) - F(v)|`` (the
    ``used`` first table columns) and ``floor`` times the king's-move distance in cells
    (``floor``: the cheapest step's cost, no more than any step's)."""
    m = pending.shape[1]
    best = np.full(m, -1.0)
    cell = np.zeros(m, dtype=np.int64)
    for v in range(labels.size):
        i = slot[labels[v]]
        if i < 0:
            continue
        rv = v if row_of.size == 0 else row_of[v]
        score = nearest[v]
        for p in range(pending.shape[0]):
            e = pending[p, i]
            lb = floor * max(abs(v // cols - e // cols), abs(v % cols - e % cols))
            re = e if row_of.size == 0 else row_of[e]
            if rv >= 0 and re >= 0:
                for k in range(used):
                    a = np.float64(tables[re, k])
                    b = np.float64(tables[rv, k])
                    if a != np.inf and b != np.inf and abs(a - b) > lb:
                        lb = abs(a - b)
            if lb < score:
                score = lb
        if score > best[i]:
            best[i] = score
            cell[i] = v
    return cell
