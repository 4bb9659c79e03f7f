"""Way points: Ramer–Douglas–Peucker on a cell path, never tempting a unit across NO-GO.

Both steps are compiled loops: RDP with an explicit stack, and the leg check walking
the same DDA cells as :func:`~service.engine.line.straight_line_cells`.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.segments import segment_cost


def simplify(xy: np.ndarray, epsilon: float) -> np.ndarray:
    """Indices of the points Ramer–Douglas–Peucker keeps (first and last included).

    Parameters
    ----------
    xy : (n, 2) float array
        Path vertices in map units.
    epsilon : float
        Largest distance, in map units, a dropped vertex may lie from the kept line.

    Examples
    --------
    >>> simplify(np.array([[0, 0], [1, 0.1], [2, 0], [3, 5]], float), 0.5).tolist()
    [0, 2, 3]
    """
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    if len(xy) <= 2:
        return np.arange(len(xy))
    return np.flatnonzero(_rdp(xy, float(epsilon)))


def safe_waypoints(
    cells: np.ndarray,
    xy: np.ndarray,
    epsilon: float,
    no_go: np.ndarray,
    corner_cutting: bool = False,
) -> np.ndarray:
    """Indices of way points along a path: RDP, then split legs that would cross NO-GO.

    A leg between two consecutive way points is safe when its straight-line cells
    hold no NO-GO cell and (unless ``corner_cutting``) no diagonal squeeze. An unsafe
    leg is split at its vertex farthest from the leg, until every leg is safe; legs
    between neighbouring path cells are steps of the path itself, so this ends.
    """
    keep = simplify(xy, epsilon)
    if len(keep) < 2:
        return keep.astype(np.int64)
    return _split_unsafe(
        np.ascontiguousarray(cells, dtype=np.int64),
        np.ascontiguousarray(xy, dtype=np.float64),
        keep.astype(np.int64),
        np.ascontiguousarray(no_go, dtype=np.bool_),
        bool(corner_cutting),
    )


@numba.njit(cache=True, nogil=True)
def _farthest(xy, i, j):  # pragma: no cover - compiled
    """The vertex strictly between ``i`` and ``j`` farthest from segment ``i-j``."""
    ax, ay = xy[i, 0], xy[i, 1]
    abx, aby = xy[j, 0] - ax, xy[j, 1] - ay
    length2 = abx * abx + aby * aby
    best, far = i + 1, -1.0
    for k in range(i + 1, j):
        px, py = xy[k, 0] - ax, xy[k, 1] - ay
        if length2 > 0.0:
            t = min(max((px * abx + py * aby) / length2, 0.0), 1.0)
            px -= t * abx
            py -= t * aby
        d = np.hypot(px, py)
        if d > far:
            best, far = k, d
    return best, far


@numba.njit(cache=True, nogil=True)
def _rdp(xy, epsilon):  # pragma: no cover
    n = xy.shape[0]
    keep = np.zeros(n, dtype=np.bool_)
    keep[0] = keep[n - 1] = True
    stack = np.empty((n, 2), dtype=np.int64)
    stack[0, 0], stack[0, 1] = 0, n - 1
    top = 1
    while top > 0:
        top -= 1
        i, j = stack[top, 0], stack[top, 1]
        if j - i < 2:
            continue
        k, d = _farthest(xy, i, j)
        if d > epsilon:
            keep[k] = True
            stack[top, 0], stack[top, 1] = i, k
            stack[top + 1, 0], stack[top + 1, 1] = k, j
            top += 2
    return keep


@numba.njit(cache=True, nogil=True)
def _leg_is_safe(r0, c0, r1, c1, no_go, corner_cutting):  # pragma: no cover
    dr, dc = r1 - r0, c1 - c0
    steps = max(abs(dr), abs(dc))
    pr, pc = r0, c0
    if no_go[pr, pc]:
        return False
    for i in range(1, steps + 1):
        t = i / steps
        r = r0 + int(np.floor(t * dr + 0.5))
        c = c0 + int(np.floor(t * dc + 0.5))
        if no_go[r, c]:
            return False
        if not corner_cutting and r != pr and c != pc and no_go[r, pc] and no_go[pr, c]:
            return False
        pr, pc = r, c
    return True


@numba.njit(cache=True, nogil=True)
def _split_unsafe(cells, xy, keep, no_go, corner_cutting):  # pragma: no cover
    out = np.empty(cells.shape[0], dtype=np.int64)
    pending = np.empty(cells.shape[0], dtype=np.int64)
    n_out = 1
    out[0] = keep[0]
    n_pending = 0
    for m in range(keep.size - 1, 0, -1):
        pending[n_pending] = keep[m]
        n_pending += 1
    while n_pending > 0:
        i, j = out[n_out - 1], pending[n_pending - 1]
        if j - i < 2 or _leg_is_safe(
            cells[i, 0], cells[i, 1], cells[j, 0], cells[j, 1], no_go, corner_cutting
        ):
            out[n_out] = j
            n_out += 1
            n_pending -= 1
            continue
        k, d = _farthest(xy, i, j)
        pending[n_pending] = k if d > 0 else (i + j) // 2
        n_pending += 1
    return out[:n_out].copy()


def safe_waypoints_exact(
    points: np.ndarray,
    xy: np.ndarray,
    epsilon: float,
    codes: np.ndarray,
    lut: np.ndarray,
    corner_cutting: bool = False,
) -> np.ndarray:
    """:func:`safe_waypoints` on a polyline of exact points (centre coordinates, as
    :mod:`.segments`): a leg is safe when the straight segment between its way points
    crosses no NO-GO cell and (unless ``corner_cutting``) squeezes through no diagonal
    gap, by the same exact crossing as the route's costs. The first and last points
    (the exact start and destination) are always kept."""
    keep = simplify(xy, epsilon)
    if len(keep) < 2:
        return keep.astype(np.int64)
    return _split_unsafe_exact(
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(xy, dtype=np.float64),
        keep.astype(np.int64),
        codes,
        lut,
        bool(corner_cutting),
    )


@numba.njit(cache=True, nogil=True)
def _split_unsafe_exact(pts, xy, keep, codes, lut, corner_cutting):  # pragma: no cover
    out = np.empty(pts.shape[0], dtype=np.int64)
    pending = np.empty(pts.shape[0], dtype=np.int64)
    n_out = 1
    out[0] = keep[0]
    n_pending = 0
    for m in range(keep.size - 1, 0, -1):
        pending[n_pending] = keep[m]
        n_pending += 1
    while n_pending > 0:
        i, j = out[n_out - 1], pending[n_pending - 1]
        if (
            j - i < 2
            or segment_cost(
                pts[i, 0], pts[i, 1], pts[j, 0], pts[j, 1], codes, lut, 1.0, 1.0, corner_cutting
            )
            < np.inf
        ):
            out[n_out] = j
            n_out += 1
            n_pending -= 1
            continue
        k, d = _farthest(xy, i, j)
        pending[n_pending] = k if d > 0 else (i + j) // 2
        n_pending += 1
    return out[:n_out].copy()
