"""The time-step walk along a polyline of exact points (:mod:`.segments` coordinates).

Each straight piece of the polyline is walked through the cells it crosses, each part
at that cell's speed ``vmax / slowness``: the same cut as the segment costs, so the
walk's time over a whole path is the path's cost over ``vmax``. The point reached is
exact (not a cell centre) and ``distance_m`` is the polyline's length up to it. A unit
stopped by a NO-GO cell (or, without corner cutting, a diagonal squeeze between two
NO-GO cells) stands :data:`STOP_SHORT_M` (or half its last piece, if that is shorter)
before the edge, inside its last passable cell, and stands still for the rest of the
step: a route can be planned from where it stands.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.grid import Grid
from service.engine.resistance import (
    DIAGONAL_SQUEEZE,
    NO_GO_CELL,
    TimeStep,
    step_result,
    stuck_at,
)
from service.engine.segments import cell_of, pieces, squeezed

#: How far short of a NO-GO edge a stopped unit stands, in map units (1 mm).
STOP_SHORT_M = 0.001

#: How a walk kernel ended (the first of the tuple it returns), and why it was stopped.
PARTIAL, BLOCKED, REACHED = 0, 1, 2
NO_GO, SQUEEZE = 1, 2


@numba.njit(cache=True, nogil=True, inline="always")
def piece_stop(s, vertex, corner_cutting, prev_r, prev_c, r, c, codes, lut):  # pragma: no cover
    """Why a walk cannot enter the piece in cell ``(r, c)`` of slowness ``s`` coming from
    cell ``(prev_r, prev_c)`` (0: it can): NO-GO, or a grid vertex crossed diagonally
    between two NO-GO cells without corner cutting."""
    if s == np.inf:
        return NO_GO
    if vertex and not corner_cutting and squeezed(prev_r, prev_c, r, c, codes, lut):
        return SQUEEZE
    return 0


@numba.njit(cache=True, nogil=True, inline="always")
def end_stop(er, ec, corner_cutting, prev_r, prev_c, codes, lut):  # pragma: no cover
    """Why a walk cannot arrive at its end, held by cell ``(er, ec)`` (0: it can): the end
    lies on the edge of a NO-GO cell (which holds it by the floor rule), or on a grid
    corner in the cell diagonal to the last one crossed, squeezed between two NO-GO cells
    (as ``segment_cost`` has it)."""
    if lut[codes[er, ec]] == np.inf:
        return NO_GO
    if not corner_cutting and squeezed(prev_r, prev_c, er, ec, codes, lut):
        return SQUEEZE
    return 0


@numba.njit(cache=True, nogil=True)
def walk_kernel(
    pts, codes, lut, res_y, res_x, vmax, limit, corner_cutting, stop_short
):  # pragma: no cover
    """``(kind, distance, time, segments done, row, col, reason, cell row, cell col,
    first piece)``: where the walk ends and why."""
    rows, cols = codes.shape
    clock = 0.0
    distance = 0.0
    last_len = 0.0
    prev_r, prev_c = cell_of(pts[0, 0], pts[0, 1], rows, cols)
    back_r, back_c = 0.0, 0.0  # direction (cells per metre) of the previous segment
    first = True
    for i in range(pts.shape[0] - 1):
        pr, pc, qr, qc = pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1]
        metres = np.hypot((qr - pr) * res_y, (qc - pc) * res_x)
        if metres == 0.0:
            continue
        t_end, cr, cc, vertex = pieces(pr, pc, qr, qc, rows, cols)
        t0 = 0.0
        for k in range(t_end.size):
            s = lut[codes[cr[k], cc[k]]]
            reason = piece_stop(
                s, vertex[k], corner_cutting, prev_r, prev_c, cr[k], cc[k], codes, lut
            )
            if reason:
                back = min(stop_short, last_len / 2.0)
                if t0 * metres >= back:
                    t = t0 - back / metres
                    r, c = pr + t * (qr - pr), pc + t * (qc - pc)
                else:  # the edge is where this segment begins: step back along the last
                    r, c = pr - back * back_r, pc - back * back_c
                return BLOCKED, distance - back, limit, i, r, c, reason, cr[k], cc[k], False
            part = (t_end[k] - t0) * metres
            need = part * s / vmax
            if clock + need > limit:
                fraction = (limit - clock) / need
                t = t0 + fraction * (t_end[k] - t0)
                r, c = pr + t * (qr - pr), pc + t * (qc - pc)
                return PARTIAL, distance + fraction * part, limit, i, r, c, 0, 0, 0, first
            clock += need
            distance += part
            last_len = part
            prev_r, prev_c = cr[k], cc[k]
            t0 = t_end[k]
            first = False
        back_r, back_c = (qr - pr) / metres, (qc - pc) / metres
    n = pts.shape[0] - 1
    er, ec = cell_of(pts[n, 0], pts[n, 1], rows, cols)
    reason = end_stop(er, ec, corner_cutting, prev_r, prev_c, codes, lut)
    if reason:  # stop short of it, as of any NO-GO edge
        back = min(stop_short, last_len / 2.0)
        r, c = pts[n, 0] - back * back_r, pts[n, 1] - back * back_c
        return BLOCKED, distance - back, limit, n, r, c, reason, er, ec, False
    return REACHED, distance, clock, n, pts[n, 0], pts[n, 1], 0, 0, 0, False


def polyline_walk(
    points: np.ndarray,
    grid: Grid,
    sampling: tuple[float, float],
    max_speed_mps: float,
    time_step_s: float,
    corner_cutting: bool = False,
) -> TimeStep:
    """Walk the polyline ``points`` (centre coordinates, start first) for ``time_step_s``
    seconds at top speed ``max_speed_mps``.

    ``position`` of the answer is the exact point reached, in centre coordinates.

    Raises
    ------
    ValueError
        If ``max_speed_mps <= 0``, ``time_step_s < 0`` or ``points`` is empty.
    """
    if not max_speed_mps > 0 or not time_step_s >= 0 or len(points) == 0:
        raise ValueError("need max_speed_mps > 0, time_step_s >= 0 and a non-empty path")
    pts = np.ascontiguousarray(points, dtype=np.float64)
    rows, cols = grid.shape
    start = cell_of(pts[0, 0], pts[0, 1], rows, cols)
    start_slowness = float(grid.lut[grid.codes[start]])
    if not np.isfinite(start_slowness):
        return stuck_at((float(pts[0, 0]), float(pts[0, 1])), start, time_step_s)
    vmax, limit = float(max_speed_mps), float(time_step_s)
    walked = walk_kernel(
        pts,
        grid.codes,
        grid.lut,
        float(sampling[0]),
        float(sampling[1]),
        vmax,
        limit,
        bool(corner_cutting),
        STOP_SHORT_M,
    )
    return step_of(walked, pts, start_slowness, vmax)


def step_of(walked: tuple, pts: np.ndarray, start_slowness: float, vmax: float) -> TimeStep:
    """The :class:`TimeStep` of what :func:`walk_kernel` returned for the polyline ``pts``
    (whose start lies in a passable cell of slowness ``start_slowness``)."""
    kind, distance, used, done, r, c, reason, br, bc, first = walked
    position = (float(r), float(c))
    if kind == REACHED:
        position = (float(pts[-1, 0]), float(pts[-1, 1]))
    blocked_cell = None if kind != BLOCKED else (int(br), int(bc))
    return step_result(
        max(float(distance), 0.0),
        float(used),
        start_slowness,
        vmax,
        position,
        reached=kind == REACHED,
        blocked_cell=blocked_cell,
        reason=None
        if blocked_cell is None
        else (NO_GO_CELL if reason == NO_GO else DIAGONAL_SQUEEZE),
        cells_passed=int(done),
        constant=bool(first),
    )


def segment_cells(p, q, shape: tuple[int, int]) -> np.ndarray:
    """The cells ``(n, 2)`` the segment ``p -> q`` crosses, in order."""
    rows, cols = shape
    _, r, c, _ = pieces(float(p[0]), float(p[1]), float(q[0]), float(q[1]), rows, cols)
    if r.size == 0:
        return np.array([cell_of(float(p[0]), float(p[1]), rows, cols)], dtype=np.int64)
    return np.column_stack((r, c)).astype(np.int64)
