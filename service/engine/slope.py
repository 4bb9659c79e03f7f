"""Slope-true distance: least-cost paths whose step lengths are 3-D.

With elevation ``z`` per cell, the step ``i -> j`` between cell centres is
``sqrt(s**2 + (z_j - z_i)**2)`` long (``= s / cos(alpha)``, ``alpha`` the mean slope
along it) instead of its planar length ``s``, and costs that length times
``(slowness_i + slowness_j) / 2``. An unknown (NaN) height on either side counts the
step as level. The search is A* with the octile distance times the smallest slowness:
a 3-D step is never shorter than its planar one, so the bound stays consistent and
the cost exact. :func:`service.engine.reference.reference_least_cost_3d` is the plain
check.

The service's routes use :mod:`.slope_points` (from exact points, the same moves and so
the same costs between centres, several times faster); :func:`find_path_3d` stays as the
centre-to-centre engine ``bench/bench_slope_routes.py`` and the viewshed tests measure.
"""

from __future__ import annotations

import heapq
import math
from functools import lru_cache

import numba
import numpy as np

from service.engine.grid import Grid
from service.engine.route import PathResult
from service.errors import NoRoute

_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


def step_lengths(
    cells: np.ndarray, sampling: tuple[float, float], elevation: np.ndarray | None = None
) -> np.ndarray:
    """Length of each step of a cell path: planar, or 3-D with ``elevation``."""
    d = np.diff(np.asarray(cells, dtype=np.int64), axis=0).astype(np.float64)
    planar = np.hypot(d[:, 0] * sampling[0], d[:, 1] * sampling[1])
    if elevation is None or len(cells) < 2:
        return planar
    z = elevation[cells[:, 0], cells[:, 1]].astype(np.float64)
    dz = np.nan_to_num(np.diff(z), nan=0.0)
    return np.sqrt(planar * planar + dz * dz)


def king_step_lengths(cells: np.ndarray, sampling: tuple[float, float]) -> np.ndarray | None:
    """:func:`step_lengths` of a planar path of king's moves, or ``None`` if the path has
    a longer step; ``cells`` int64 and C-contiguous.

    The same numbers bit for bit (each length is looked up in a 3 x 3 table that
    ``np.hypot`` made as :func:`step_lengths` does), without the five NumPy calls, each
    a microsecond or more, that a walk of a time step would otherwise make.
    """
    ok, lengths = _king_lengths(cells, _king_table(float(sampling[0]), float(sampling[1])))
    return lengths if ok else None


@lru_cache(maxsize=64)
def _king_table(res_y: float, res_x: float) -> np.ndarray:
    """``table[dr + 1, dc + 1]``: the planar length of the step ``(dr, dc)``."""
    d = np.array([(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)], dtype=np.float64)
    return np.hypot(d[:, 0] * res_y, d[:, 1] * res_x).reshape(3, 3)


@numba.njit(cache=True, nogil=True)
def _king_lengths(cells, table):  # pragma: no cover - compiled
    n = cells.shape[0]
    out = np.empty(max(n - 1, 0), dtype=np.float64)
    for i in range(n - 1):
        dr = cells[i + 1, 0] - cells[i, 0]
        dc = cells[i + 1, 1] - cells[i, 1]
        if dr < -1 or dr > 1 or dc < -1 or dc > 1:
            return False, out
        out[i] = table[dr + 1, dc + 1]
    return True, out


def find_path_3d(
    grid: Grid,
    elevation: np.ndarray,
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float],
    corner_cutting: bool,
) -> PathResult:
    """The least-cost path from ``start`` to ``dest`` with 3-D step lengths.

    Parameters
    ----------
    grid : Grid
        Codes and slowness table (``inf`` = NO-GO).
    elevation : 2-D float array
        Ground height per cell (m) on the grid's shape; NaN where unknown.
    start, dest : (row, col)
    sampling : (res_y, res_x)
    corner_cutting : bool
        Allow diagonal steps between two NO-GO cells.

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or ``dest`` cannot be reached.
    ValueError
        If ``elevation`` is not on the grid's shape.
    """
    if elevation.shape != grid.shape:
        raise ValueError(f"elevation shape {elevation.shape} is not the grid's {grid.shape}")
    rows, cols = grid.shape
    s, d = int(start[0]) * cols + int(start[1]), int(dest[0]) * cols + int(dest[1])
    flat = grid.codes.ravel()
    if not (np.isfinite(grid.lut[flat[s]]) and np.isfinite(grid.lut[flat[d]])):
        raise NoRoute(
            f"no route from cell {tuple(start)} to cell {tuple(dest)}: an endpoint is NO-GO"
        )
    cost, parent, expanded = _search(
        grid.codes,
        grid.lut,
        elevation,
        s,
        d,
        float(sampling[0]),
        float(sampling[1]),
        bool(corner_cutting),
        grid.min_slowness,
    )
    if not math.isfinite(cost):
        raise NoRoute(
            f"no route from cell {tuple(start)} to cell {tuple(dest)}: it is closed off by NO-GO"
        )
    back = [d]
    while back[-1] != s:
        back.append(int(parent[back[-1]]))
    ids = np.array(back[::-1], dtype=np.int64)
    return PathResult(np.column_stack((ids // cols, ids % cols)), float(cost), expanded)


@numba.njit(cache=True, nogil=True)
def _search(codes, lut, elev, s, d, res_y, res_x, cut, hmin):  # pragma: no cover
    rows, cols = codes.shape
    n = rows * cols
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    tr, tc = d // cols, d % cols
    diag = math.hypot(res_y, res_x)
    g[s] = 0.0
    heap = [(0.0, s)]
    expanded = 0
    while heap:
        _, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        expanded += 1
        if u == d:
            return g[d], parent, expanded
        ur, uc = u // cols, u % cols
        su, zu = lut[codes[ur, uc]], np.float64(elev[ur, uc])
        for k in range(8):
            vr, vc = ur + _DR[k], uc + _DC[k]
            if vr < 0 or vr >= rows or vc < 0 or vc >= cols:
                continue
            sv = lut[codes[vr, vc]]
            if sv == np.inf:
                continue
            if k >= 4 and not cut:
                if lut[codes[ur, vc]] == np.inf and lut[codes[vr, uc]] == np.inf:
                    continue
            planar = diag if k >= 4 else (res_y if k < 2 else res_x)
            dz = np.float64(elev[vr, vc]) - zu
            if dz != dz:
                dz = 0.0
            v = vr * cols + vc
            nd = g[u] + math.sqrt(planar * planar + dz * dz) * (su + sv) / 2.0
            if nd < g[v]:
                g[v] = nd
                parent[v] = u
                h = _octile(abs(vr - tr), abs(vc - tc), res_y, res_x, diag) * hmin
                heapq.heappush(heap, (nd + h, v))
    return np.inf, parent, expanded


@numba.njit(cache=True, nogil=True, inline="always")
def _octile(a, b, hy, hx, hd):  # pragma: no cover
    if a < b:
        return a * hd + (b - a) * hx
    return b * hd + (a - b) * hy
