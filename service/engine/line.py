"""Straight-line cells between two cells (8-connected, no gaps)."""

from __future__ import annotations

import numpy as np


def straight_line_cells(start: tuple[int, int], dest: tuple[int, int]) -> np.ndarray:
    """Cells of the segment from ``start`` to ``dest``, both included, in order.

    One cell per step along the major axis, the minor axis rounded half up, so
    consecutive cells are 8-neighbours (a DDA line, the same cells as Bresenham).

    Examples
    --------
    >>> straight_line_cells((0, 0), (2, 4)).tolist()
    [[0, 0], [1, 1], [1, 2], [2, 3], [2, 4]]
    >>> straight_line_cells((3, 3), (3, 3)).tolist()
    [[3, 3]]
    """
    (r0, c0), (r1, c1) = start, dest
    dr, dc = r1 - r0, c1 - c0
    steps = max(abs(dr), abs(dc))
    if steps == 0:
        return np.array([[r0, c0]], dtype=np.int64)
    t = np.arange(steps + 1, dtype=np.float64) / steps
    rows = r0 + np.floor(t * dr + 0.5).astype(np.int64)
    cols = c0 + np.floor(t * dc + 0.5).astype(np.int64)
    return np.column_stack((rows, cols))


def step_lengths(cells: np.ndarray, sampling: tuple[float, float]) -> np.ndarray:
    """Centre-to-centre length of each step of a cell path, in map units."""
    d = np.diff(cells, axis=0).astype(np.float64)
    return np.hypot(d[:, 0] * sampling[0], d[:, 1] * sampling[1])


def squeezed_steps(cells: np.ndarray, no_go: np.ndarray) -> np.ndarray:
    """Which steps are diagonal with both orthogonal neighbours NO-GO (a squeeze)."""
    if len(cells) < 2:
        return np.zeros(0, dtype=bool)
    a, b = cells[:-1], cells[1:]
    diagonal = (a[:, 0] != b[:, 0]) & (a[:, 1] != b[:, 1])
    return diagonal & no_go[b[:, 0], a[:, 1]] & no_go[a[:, 0], b[:, 1]]


def blocked_steps(cells: np.ndarray, no_go: np.ndarray, corner_cutting: bool) -> np.ndarray:
    """Which steps of a path cannot be taken: into NO-GO, or (by default) a squeeze."""
    if len(cells) < 2:
        return np.zeros(0, dtype=bool)
    into_no_go = no_go[cells[1:, 0], cells[1:, 1]]
    if corner_cutting:
        return into_no_go
    return into_no_go | squeezed_steps(cells, no_go)
