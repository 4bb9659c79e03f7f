"""Way points: Ramer–Douglas–Peucker on a cell path, never tempting a unit across NO-GO."""

from __future__ import annotations

import numpy as np

from service.engine.line import blocked_steps, straight_line_cells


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
    n = len(xy)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        k, d = _farthest(xy, i, j)
        if d > epsilon:
            keep[k] = True
            stack.extend(((i, k), (k, j)))
    return np.flatnonzero(keep)


def _farthest(xy: np.ndarray, i: int, j: int) -> tuple[int, float]:
    """The vertex strictly between ``i`` and ``j`` farthest from segment ``i-j``."""
    a, b = xy[i], xy[j]
    inner = xy[i + 1 : j]
    ab = b - a
    length2 = float(ab @ ab)
    if length2 == 0.0:
        dist = np.hypot(*(inner - a).T)
    else:
        t = np.clip((inner - a) @ ab / length2, 0.0, 1.0)
        dist = np.hypot(*(inner - (a + t[:, None] * ab)).T)
    k = int(np.argmax(dist))
    return i + 1 + k, float(dist[k])


def safe_waypoints(
    cells: np.ndarray, xy: np.ndarray, epsilon: float, no_go: np.ndarray,
    corner_cutting: bool = False,
) -> np.ndarray:
    """Indices of way points along a path: RDP, then split legs that would cross NO-GO.

    A leg between two consecutive way points is safe when its straight-line cells
    hold no NO-GO cell and (unless ``corner_cutting``) no diagonal squeeze. An unsafe
    leg is split at its vertex farthest from the leg, until every leg is safe; legs
    between neighbouring path cells are steps of the path itself, so this ends.
    """
    keep = list(simplify(xy, epsilon))
    out = [keep[0]]
    pending = keep[1:][::-1]
    while pending:
        i, j = out[-1], pending[-1]
        if j - i < 2 or _leg_is_safe(cells[i], cells[j], no_go, corner_cutting):
            out.append(pending.pop())
            continue
        k, d = _farthest(xy, i, j)
        pending.append(k if d > 0 else (i + j) // 2)
    return np.asarray(out, dtype=np.int64)


def _leg_is_safe(a, b, no_go: np.ndarray, corner_cutting: bool) -> bool:
    line = straight_line_cells((int(a[0]), int(a[1])), (int(b[0]), int(b[1])))
    if no_go[line[:, 0], line[:, 1]].any():
        return False
    return not blocked_steps(line, no_go, corner_cutting).any()
