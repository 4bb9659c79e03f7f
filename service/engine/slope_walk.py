"""The time-step walk along a polyline over the ground (slope-true distance).

The walk of :mod:`.walk` with 3-D lengths: each straight piece is cut by the cells it
crosses (slowness) and by the integer lines (the ground, :mod:`.surface`); on each part
the unit covers 3-D length at ``vmax / slowness``, so the walk's time over a whole route
is its slope-true cost (:mod:`.slope_points`) over ``vmax``. Where the time runs out the
closed-form arc length is inverted (bisection on the piece's parameter, to the last
bit), so ``position`` is the exact planar point reached and ``distance_m`` the 3-D
length walked over the ground to it. A unit stopped by NO-GO stands
:data:`~.walk.STOP_SHORT_M` (planar) short of the edge, as on the planar walk.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from service.engine.grid import Grid
from service.engine.resistance import TimeStep, stuck_at
from service.engine.segments import cell_of, pieces
from service.engine.slope_points import moves_of
from service.engine.surface import arc, profile
from service.engine.walk import (
    BLOCKED,
    PARTIAL,
    REACHED,
    STOP_SHORT_M,
    end_stop,
    piece_stop,
    step_of,
)


@numba.njit(cache=True, nogil=True)
def _arc_to(pr, pc, qr, qc, elev, res_y, res_x, dr, dc, t):  # pragma: no cover - compiled
    """3-D length of piece ``p -> q`` from its start to parameter ``t``."""
    metres = math.hypot((qr - pr) * res_y, (qc - pc) * res_x)
    t_end, qa, qb = profile(pr, pc, qr, qc, elev, res_y, res_x, dr, dc)
    total = 0.0
    t0 = 0.0
    for m in range(t_end.size):
        total += arc(qa[m], qb[m], metres, t0, min(t_end[m], t))
        t0 = t_end[m]
        if t0 >= t:
            break
    return total


@numba.njit(cache=True, nogil=True)
def _invert(a, b, metres, lo, hi, want):  # pragma: no cover - compiled
    """The parameter ``t`` in ``[lo, hi]`` where ``arc(lo, t) = want`` (monotone)."""
    x0, x1 = lo, hi
    for _ in range(200):
        mid = 0.5 * (x0 + x1)
        if mid <= x0 or mid >= x1:
            break
        if arc(a, b, metres, lo, mid) < want:
            x0 = mid
        else:
            x1 = mid
    return 0.5 * (x0 + x1)


@numba.njit(cache=True, nogil=True)
def _walk3d(
    pts, codes, lut, elev, res_y, res_x, dr, dc, vmax, limit, corner_cutting, stop_short
):  # pragma: no cover - compiled
    """``(kind, distance, time, segments done, row, col, reason, cell row, cell col,
    first piece)`` as :func:`~.walk.polyline_walk`'s kernel, lengths 3-D."""
    rows, cols = codes.shape
    clock = 0.0
    distance = 0.0
    last_len = 0.0
    prev_r, prev_c = cell_of(pts[0, 0], pts[0, 1], rows, cols)
    back_r, back_c = 0.0, 0.0
    lp = -1  # the previous segment walked (for a stop on its end)
    before_lp = 0.0  # the 3-D distance at its start
    first = True
    for i in range(pts.shape[0] - 1):
        pr, pc, qr, qc = pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1]
        metres = math.hypot((qr - pr) * res_y, (qc - pc) * res_x)
        if metres == 0.0:
            continue
        start_distance = distance
        c_end, cr, ccol, vertex = pieces(pr, pc, qr, qc, rows, cols)
        t_end, qa, qb = profile(pr, pc, qr, qc, elev, res_y, res_x, dr, dc)
        j = 0
        t0 = 0.0
        for k in range(c_end.size):
            s = lut[codes[cr[k], ccol[k]]]
            reason = piece_stop(
                s, vertex[k], corner_cutting, prev_r, prev_c, cr[k], ccol[k], codes, lut
            )
            if reason:
                back = min(stop_short, last_len / 2.0)
                if t0 * metres >= back:
                    t = t0 - back / metres
                    r, c = pr + t * (qr - pr), pc + t * (qc - pc)
                    d = start_distance + _arc_to(pr, pc, qr, qc, elev, res_y, res_x, dr, dc, t)
                else:
                    r, c = pr - back * back_r, pc - back * back_c
                    d = distance
                    if lp >= 0:
                        a0, a1 = pts[lp, 0], pts[lp, 1]
                        b0, b1 = pts[lp + 1, 0], pts[lp + 1, 1]
                        m_lp = math.hypot((b0 - a0) * res_y, (b1 - a1) * res_x)
                        t = 1.0 - back / m_lp
                        d = before_lp + _arc_to(a0, a1, b0, b1, elev, res_y, res_x, dr, dc, t)
                return BLOCKED, d, limit, i, r, c, reason, cr[k], ccol[k], False
            hi = c_end[k]
            while True:
                top = min(hi, t_end[j])
                part = arc(qa[j], qb[j], metres, t0, top)
                need = part * s / vmax
                if clock + need > limit:
                    want = (limit - clock) * vmax / s
                    t = _invert(qa[j], qb[j], metres, t0, top, want)
                    r, c = pr + t * (qr - pr), pc + t * (qc - pc)
                    walked = arc(qa[j], qb[j], metres, t0, t)
                    return PARTIAL, distance + walked, limit, i, r, c, 0, 0, 0, first
                clock += need
                distance += part
                t0 = top
                if t_end[j] <= hi and j < t_end.size - 1:
                    j += 1
                if t0 >= hi:
                    break
            last_len = (c_end[k] - (c_end[k - 1] if k > 0 else 0.0)) * metres
            prev_r, prev_c = cr[k], ccol[k]
            first = False
        back_r, back_c = (qr - pr) / metres, (qc - pc) / metres
        lp, before_lp = i, start_distance
    n = pts.shape[0] - 1
    er, ec = cell_of(pts[n, 0], pts[n, 1], rows, cols)
    reason = end_stop(er, ec, corner_cutting, prev_r, prev_c, codes, lut)
    if reason:
        back = min(stop_short, last_len / 2.0)
        r, c = pts[n, 0] - back * back_r, pts[n, 1] - back * back_c
        d = distance
        if lp >= 0:
            a0, a1, b0, b1 = pts[lp, 0], pts[lp, 1], pts[lp + 1, 0], pts[lp + 1, 1]
            t = 1.0 - back / math.hypot((b0 - a0) * res_y, (b1 - a1) * res_x)
            d = before_lp + _arc_to(a0, a1, b0, b1, elev, res_y, res_x, dr, dc, t)
        return BLOCKED, d, limit, n, r, c, reason, er, ec, False
    return REACHED, distance, clock, n, pts[n, 0], pts[n, 1], 0, 0, 0, False


def slope_polyline_walk(
    points: np.ndarray,
    grid: Grid,
    elevation: np.ndarray,
    sampling: tuple[float, float],
    max_speed_mps: float,
    time_step_s: float,
    corner_cutting: bool = False,
    neighbours: int = 8,
) -> TimeStep:
    """Walk the polyline ``points`` (centre coordinates) over the ground for
    ``time_step_s`` seconds at top speed ``max_speed_mps`` (``neighbours`` says which
    move segments the ground runs straight along, :mod:`.surface`).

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
    dr, dc = moves_of(neighbours)
    vmax, limit = float(max_speed_mps), float(time_step_s)
    walked = _walk3d(
        pts,
        grid.codes,
        grid.lut,
        elevation,
        float(sampling[0]),
        float(sampling[1]),
        dr,
        dc,
        vmax,
        limit,
        bool(corner_cutting),
        STOP_SHORT_M,
    )
    return step_of(walked, pts, start_slowness, vmax)
