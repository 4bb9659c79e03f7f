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
from dataclasses import dataclass

import numba
import numpy as np

from service.engine.astar import DC, DR
from service.engine.dial import dial
from service.engine.grid import Grid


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
    dist = np.empty(rows * cols, dtype=np.float64)
    finite = grid.lut[np.isfinite(grid.lut)]
    smin = float(finite.min()) if finite.size else 1.0
    smax = float(finite.max()) if finite.size else 1.0
    width = min(res_y, res_x) * smin  # no step costs less: cells in a bucket are final
    kappa = 0.0
    if farthest:
        roots = np.concatenate((roots, np.empty((count - 1, roots.shape[1]), np.int64)))
        slot = _region_slots(labels, min_region)
        nearest = np.full(rows * cols, np.inf)
    for j in range(count):
        if should_stop is not None and should_stop():
            return None
        if farthest and j > 0:
            roots[j] = _farthest_cells(labels.ravel(), slot, roots.shape[1], nearest)
        top = dial(
            grid.codes, grid.lut, roots[j], res_y, res_x, width, np.hypot(res_y, res_x) * smax, dist
        )
        if farthest:
            np.minimum(nearest, dist, out=nearest)
        column, kappa_j = _lipschitz_column(dist, top, width, grid, res_y, res_x, covered, row_of)
        tables[:, j] = column
        kappa = max(kappa, kappa_j)
        if progress is not None:
            progress(j + 1)
    cells = np.stack((roots // cols, roots % cols), axis=-1)
    return Landmarks(tables, row_of, cells, kappa, time.perf_counter() - began)


def _region_slots(labels: np.ndarray, min_region: int) -> np.ndarray:
    """Region label -> its column in the landmark roots (``-1``: too small for any)."""
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    big = np.flatnonzero(sizes >= max(min_region, 1))
    slot = np.full(sizes.size, -1, dtype=np.int64)
    slot[big] = np.arange(big.size)
    return slot


@numba.njit(cache=True, nogil=True)
def _farthest_cells(labels, slot, m, nearest):  # pragma: no cover - compiled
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
