"""Landmark lower bounds (ALT): potentials that make A* exact and fast.

For a landmark ``L`` the distance ``D(L, v)`` satisfies ``|D(L, u) - D(L, v)| <= w(u, v)``
on every step ``u -> v``; hence ``|D(L, t) - D(L, v)|`` is a consistent lower bound of
the cost from ``v`` to ``t``. Any table ``F`` with that *1-Lipschitz* property works, so
we store ``F = float32(D * (1 - kappa))``: the small shrink ``kappa`` absorbs the float32
rounding, and :func:`lipschitz_violations` checks the property on every edge before a
table is used. A violation shrinks ``kappa`` and the column is redone.

Tables are computed on the corner-cutting graph (a superset of the default graph's
steps, with the same costs): a potential that is 1-Lipschitz there is 1-Lipschitz on
the default graph too, so one table set serves both modes exactly.

Landmarks are chosen *farthest* first: a large region's first landmark is its cell
farthest from its centroid, each next one the cell farthest in cost from the landmarks
chosen so far (the distances are those the tables are made of, so this costs one pass
a slot). The older choice, the rim of each region in ``k`` angular sectors
(:func:`choose_landmarks`), remains as ``selection="rim"``. Slot ``j`` of the table
holds, for every region, the distance to that region's ``j``-th landmark: regions are
disjoint, so one multi-source search per slot fills them all.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np

from service.engine.astar import DC, DR
from service.engine.dial import dial
from service.engine.grid import Grid
from service.engine.landmark_choice import (
    choose_landmarks,
    farthest_cells,
    paired_cells,
    region_slots,
)


@dataclass(frozen=True, eq=False)
class Landmarks:
    """Landmark potentials: ``tables[row_of[cell], slot]`` (float32).

    ``row_of`` maps a cell to its table row (``-1``: no landmarks in its region, or
    NO-GO); it is empty when every cell has its own row (``tables[cell, slot]``).
    Rows exist only for cells of regions with landmarks when that saves memory, as on
    a coast where most cells are sea.
    """

    tables: np.ndarray
    row_of: np.ndarray
    cells: np.ndarray  # (slots, regions, 2) landmark cells
    kappa: float
    seconds: float

    @property
    def count(self) -> int:
        return int(self.tables.shape[1])

    @property
    def nbytes(self) -> int:
        return int(self.tables.nbytes + self.row_of.nbytes)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """What the search kernel takes: ``(tables, row_of)``."""
        return self.tables, self.row_of


def table_bytes(cells: int, count: int, rows: int | None = None) -> int:
    """Bytes of ``count`` landmarks on ``cells`` cells, dense or with ``rows`` rows."""
    if rows is None:
        return 4 * cells * count
    return 4 * rows * count + 4 * cells


def plan(labels: np.ndarray, count: int, min_region: int, max_bytes: int) -> tuple[int, bool]:
    """``(landmarks that fit in max_bytes, compact?)`` for these region labels."""
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    covered = int(sizes[sizes >= max(min_region, 1)].sum())
    cells = labels.size
    compact = table_bytes(cells, count, covered) < 0.75 * table_bytes(cells, count)
    if compact:
        fit = (max_bytes - 4 * cells) // max(4 * covered, 1)
    else:
        fit = max_bytes // (4 * cells)
    return int(max(min(count, fit), 0)), compact


def build_landmarks(
    grid: Grid,
    sampling: tuple[float, float],
    labels: np.ndarray,
    count: int = 8,
    min_region: int = 1000,
    should_stop: Callable[[], bool] | None = None,
    progress: Callable[[int], None] | None = None,
    compact: bool | None = None,
    selection: str = "farthest",
    threads: int = 1,
) -> Landmarks | None:
    """Compute the tables (``None`` if stopped early or no region is large enough).

    Parameters
    ----------
    grid : Grid
        The cost grid.
    sampling : (res_y, res_x)
        Cell size in map units.
    labels : 2-D int array
        8-connected region labels of the passable cells (0 = NO-GO).
    count, min_region : int
        Landmarks per region, and the smallest region that gets them.
    should_stop, progress : callables, optional
        Polled between slots; ``progress`` gets the number of slots done.
    compact : bool, optional
        Rows only for cells of regions with landmarks (default: when that saves a
        quarter of the memory, see :func:`plan`).
    selection : ``"farthest"`` or ``"rim"``
        ``"farthest"``: each region's first landmark is its cell farthest from its
        centroid, each next one the cell farthest (in cost) from those chosen so far;
        ``"rim"``: :func:`choose_landmarks`. On the seeded 4096 x 4096 terrain farthest
        landmarks let A* expand a fifth fewer cells (``bench/bench_cold.py``).
    threads : int
        Tables computed at once (each takes 29 bytes a cell while it runs; 1 by default,
        the router passes ``RouterConfig.landmark_threads``, 2: 16 tables of 4096 x 4096
        took 89 s with one thread and 50 s with two on a quiet machine here). Farthest
        landmarks then come in groups: the first of a group is the cell farthest from
        those chosen before, each next one the farthest from those *and* from a lower
        bound of its cost to the group's earlier ones (:func:`paired_cells`).

    Raises
    ------
    ValueError
        If ``count < 1`` or ``selection`` is neither.
    """
    if count < 1:
        raise ValueError(f"need at least one landmark, got {count}")
    if selection not in ("farthest", "rim"):
        raise ValueError(f"landmark selection must be 'farthest' or 'rim', got {selection!r}")
    began = time.perf_counter()
    farthest = selection == "farthest"
    roots = choose_landmarks(labels, 1 if farthest else count, min_region)
    if roots.shape[1] == 0:
        return None
    rows, cols = grid.shape
    res_y, res_x = float(sampling[0]), float(sampling[1])
    if compact is None:
        compact = plan(labels, count, min_region, 1 << 62)[1]
    if compact:
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        covered = np.flatnonzero((sizes >= max(min_region, 1))[labels.ravel()])
        row_of = np.full(rows * cols, -1, dtype=np.int32)
        row_of[covered] = np.arange(covered.size, dtype=np.int32)
    else:
        covered = None
        row_of = np.zeros(0, dtype=np.int32)
    tables = np.empty((rows * cols if covered is None else covered.size, count), dtype=np.float32)
    finite = grid.lut[np.isfinite(grid.lut)]
    smin = float(finite.min()) if finite.size else 1.0
    smax = float(finite.max()) if finite.size else 1.0
    width = min(res_y, res_x) * smin  # no step costs less: cells in a bucket are final
    kappa = 0.0
    n_regions = roots.shape[1]
    if farthest:
        roots = np.concatenate((roots, np.empty((count - 1, n_regions), np.int64)))
        slot = region_slots(labels, min_region)
        nearest = np.full(rows * cols, np.inf)
    dists = [np.empty(rows * cols, dtype=np.float64) for _ in range(max(threads, 1))]
    max_step = np.hypot(res_y, res_x) * smax

    def column(j: int, dist: np.ndarray):
        top = dial(grid.codes, grid.lut, roots[j], res_y, res_x, width, max_step, dist)
        return _lipschitz_column(dist, top, width, grid, res_y, res_x, covered, row_of)

    with ThreadPoolExecutor(max(threads, 1)) as pool:  # the kernels release the GIL
        j = 0
        while j < count:
            if should_stop is not None and should_stop():
                return None
            group = list(range(j, min(j + max(threads, 1), count)))
            if farthest:
                _choose_group(roots, group, labels, slot, nearest, tables, row_of, width)
            for i, (col, kappa_j) in enumerate(pool.map(column, group, dists)):
                tables[:, group[i]] = col
                kappa = max(kappa, kappa_j)
                if farthest:
                    np.minimum(nearest, dists[i], out=nearest)
            j += len(group)
            if progress is not None:
                progress(j)
    cells = np.stack((roots // cols, roots % cols), axis=-1)
    return Landmarks(tables, row_of, cells, kappa, time.perf_counter() - began)


def _choose_group(roots, group, labels, slot, nearest, tables, row_of, floor) -> None:
    """Fill ``roots[group]`` farthest-first (slot 0, the rim's farthest cell, is chosen)."""
    cols = labels.shape[1]
    flat = labels.ravel()
    for j in group:
        if j == group[0]:
            if j > 0:
                roots[j] = farthest_cells(flat, slot, roots.shape[1], nearest)
            continue
        pending = np.ascontiguousarray(roots[group[0] : j])
        roots[j] = paired_cells(flat, slot, nearest, pending, tables, group[0], row_of, cols, floor)


def _lipschitz_column(dist, top, width, grid, res_y, res_x, covered, row_of):
    """``float32(dist * (1 - kappa))`` with the smallest tried ``kappa`` that checks out."""
    # Rounding moves each value by at most half an ulp of the largest distance; a
    # shrink of kappa turns the lightest step's slack into twice that.
    kappa = min(max(4.0 * top * 2.0**-24 / max(width, 1e-300), 1e-7), 0.05)
    values = dist if covered is None else dist[covered]
    while True:
        column = (values * (1.0 - kappa)).astype(np.float32)
        if lipschitz_violations(column[:, None], grid, (res_y, res_x), row_of) == 0:
            return column, kappa
        if kappa >= 0.5:  # pragma: no cover - cannot happen with finite costs
            return np.zeros_like(column), 1.0
        kappa *= 4.0


def lipschitz_violations(
    tables: np.ndarray, grid: Grid, sampling: tuple[float, float], row_of: np.ndarray | None = None
) -> int:
    """How many (edge, slot) pairs break ``|F(u) - F(v)| <= w(u, v)`` on the
    corner-cutting graph (0 means the tables are safe lower bounds in both modes).

    ``row_of`` as in :class:`Landmarks` (``None`` or empty: a row per cell).
    """
    rows = np.zeros(0, dtype=np.int32) if row_of is None else row_of
    return int(
        _violations(grid.codes, grid.lut, tables, rows, float(sampling[0]), float(sampling[1]))
    )


@numba.njit(cache=True, nogil=True)
def _violations(codes, lut, tables, row_of, res_y, res_x):  # pragma: no cover - compiled
    rows, cols = codes.shape
    count = tables.shape[1]
    bad = 0
    for r in range(rows):
        for c in range(cols):
            su = lut[codes[r, c]]
            if su == np.inf:
                continue
            u = r * cols + c
            for k in (1, 3, 6, 7):  # down, right, down-left, down-right: each edge once
                vr = r + DR[k]
                vc = c + DC[k]
                if vr < 0 or vr >= rows or vc < 0 or vc >= cols:
                    continue
                sv = lut[codes[vr, vc]]
                if sv == np.inf:
                    continue
                w = np.hypot(DR[k] * res_y, DC[k] * res_x) / 2.0 * (su + sv)
                v = vr * cols + vc
                ru = u if row_of.size == 0 else row_of[u]
                rv = v if row_of.size == 0 else row_of[v]
                if ru < 0 and rv < 0:
                    continue  # a region without landmarks
                if ru < 0 or rv < 0:
                    bad += count  # neighbours always share a region: a broken index
                    continue
                for j in range(count):
                    a = np.float64(tables[ru, j])
                    b = np.float64(tables[rv, j])
                    if a == np.inf and b == np.inf:
                        continue
                    if not abs(a - b) <= w:
                        bad += 1
    return bad
