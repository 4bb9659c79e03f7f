"""The time-step walk: how far a unit gets along a cell path in one time step.

Each step ``i -> j`` of length ``s`` is walked in two halves, the first at the speed
of cell ``i`` and the second at that of ``j`` (``v = vmax (1 - r) = vmax / slowness``),
so its time is ``s / (2 vmax) * (slowness_i + slowness_j)``. A step into NO-GO (or, by
default, a diagonal squeeze between two NO-GO cells) is walked up to the shared edge,
where the unit stops for the rest of the step. Then::

    mean_speed    = distance_covered / time_used
    speed_factor  = mean_speed / vmax
    resistance    = 1 - speed_factor

The walk is a compiled loop over the path that stops where the time step ends, so a
60 s step costs what it covers, not the path's length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from service.engine.grid import Grid, as_grid
from service.engine.slope import king_step_lengths, step_lengths

NO_GO_CELL = "no_go_cell"
DIAGONAL_SQUEEZE = "diagonal_squeeze"


@dataclass(frozen=True)
class TimeStep:
    """What one time step along a path amounts to.

    ``position`` is in fractional cell indices ``(row, col)`` of the point reached;
    ``blocked_cell`` is the cell the unit could not enter, if it was stopped.
    """

    resistance: float
    speed_factor: float
    mean_speed_mps: float
    distance_m: float
    time_s: float
    position: tuple[float, float]
    reached_destination: bool
    blocked: bool
    blocked_cell: tuple[int, int] | None = None
    blocked_reason: str | None = None
    cells_passed: int = 0


def time_step_walk(
    cells: np.ndarray,
    slowness: np.ndarray | Grid,
    sampling: tuple[float, float],
    max_speed_mps: float,
    time_step_s: float,
    corner_cutting: bool = False,
    elevation: np.ndarray | None = None,
) -> TimeStep:
    """Walk ``cells`` for ``time_step_s`` seconds at top speed ``max_speed_mps``.

    Parameters
    ----------
    cells : (n, 2) int array
        The path, start cell first; consecutive cells are 8-neighbours.
    slowness : 2-D float array, or a :class:`~service.engine.grid.Grid`
        ``1 / (1 - r)`` per cell, ``inf`` on NO-GO (a cost raster works too).
    sampling : (res_y, res_x)
        Cell size in map units.
    max_speed_mps, time_step_s : float
        ``vmax > 0`` and ``T >= 0``.
    corner_cutting : bool
        If true, a diagonal step between two NO-GO cells is allowed.
    elevation : 2-D float array, optional
        Ground height per cell (m): steps are then 3-D long (slope-true distance,
        :mod:`.slope`).

    Raises
    ------
    ValueError
        If ``max_speed_mps <= 0``, ``time_step_s < 0`` or ``cells`` is empty.
    """
    if not max_speed_mps > 0 or not time_step_s >= 0 or len(cells) == 0:
        raise ValueError("need max_speed_mps > 0, time_step_s >= 0 and a non-empty path")
    grid = as_grid(slowness)
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    start = (int(cells[0, 0]), int(cells[0, 1]))
    start_slowness = float(grid.lut[grid.codes[start[0], start[1]]])
    if not math.isfinite(start_slowness):  # a Python float: math, not a NumPy call
        return stuck_at(start, start, time_step_s)
    vmax, limit = float(max_speed_mps), float(time_step_s)
    lengths = None if elevation is not None else king_step_lengths(cells, sampling)
    if lengths is None:  # 3-D lengths, or a path with knight's moves
        lengths = step_lengths(cells, sampling, elevation)
        if len(cells) > 1 and np.abs(np.diff(cells, axis=0)).max() > 1:
            return _walk_with_knight_steps(
                cells, grid, lengths, vmax, limit, corner_cutting, start_slowness
            )
    kind, distance, time_used, half, fraction = _walk(
        cells, grid.codes, grid.lut, lengths, vmax, limit, bool(corner_cutting)
    )
    if kind == _PARTIAL:
        # Inside the first half-step the unit moved at its start cell's speed throughout:
        # say so exactly (distance / time loses all precision for a tiny time step).
        return step_result(
            distance,
            limit,
            start_slowness,
            vmax,
            _position(cells, half, fraction),
            reached=False,
            cells_passed=(half + 1) // 2,
            constant=half == 0,
        )
    if kind == _BLOCKED:
        step = half // 2
        rb, cb = (int(v) for v in cells[step + 1])
        reason = NO_GO_CELL if np.isinf(grid.lut[grid.codes[rb, cb]]) else DIAGONAL_SQUEEZE
        return step_result(
            distance,
            limit,
            start_slowness,
            vmax,
            _position(cells, half, 1.0),
            reached=False,
            blocked_cell=(rb, cb),
            reason=reason,
            cells_passed=step,
        )
    end = (float(cells[-1, 0]), float(cells[-1, 1]))
    return step_result(
        distance, time_used, start_slowness, vmax, end, reached=True, cells_passed=len(cells) - 1
    )


_PARTIAL, _BLOCKED, _REACHED = 0, 1, 2


@numba.njit(cache=True, nogil=True)
def _walk(cells, codes, lut, lengths, vmax, limit, corner_cutting):  # pragma: no cover
    """``(kind, distance, time used, half-step index, fraction through it)``.

    Half-steps are walked in order, ``2 i`` and ``2 i + 1`` for step ``i``; a blocked
    step's first half is walked up to the shared edge, then the unit stops.
    """
    clock = 0.0
    distance = 0.0
    for i in range(cells.shape[0] - 1):
        ra, ca = cells[i, 0], cells[i, 1]
        rb, cb = cells[i + 1, 0], cells[i + 1, 1]
        half = lengths[i] / 2.0
        sa = lut[codes[ra, ca]]
        sb = lut[codes[rb, cb]]
        blocked = sb == np.inf
        if not blocked and not corner_cutting and ra != rb and ca != cb:
            blocked = lut[codes[rb, ca]] == np.inf and lut[codes[ra, cb]] == np.inf
        need = half * sa / vmax
        if clock + need > limit:
            fraction = (limit - clock) / need
            return _PARTIAL, distance + fraction * half, limit, 2 * i, fraction
        clock += need
        distance += half
        if blocked:
            return _BLOCKED, distance, limit, 2 * i, 1.0
        need = half * sb / vmax
        if clock + need > limit:
            fraction = (limit - clock) / need
            return _PARTIAL, distance + fraction * half, limit, 2 * i + 1, fraction
        clock += need
        distance += half
    return _REACHED, distance, clock, 0, 0.0


def _walk_with_knight_steps(
    cells, grid, lengths, vmax, limit, corner_cutting, start_slowness
) -> TimeStep:
    """The walk of a 16-neighbour path: a knight's move is walked a quarter in each of
    the four cells its segment crosses (:mod:`.knight`), a king's move half in each."""
    kind, distance, time_used, step, piece, pieces, fraction = _walk_pieces(
        cells, grid.codes, grid.lut, lengths, vmax, limit, bool(corner_cutting)
    )
    if kind == _REACHED:
        end = (float(cells[-1, 0]), float(cells[-1, 1]))
        return step_result(
            distance,
            time_used,
            start_slowness,
            vmax,
            end,
            reached=True,
            cells_passed=len(cells) - 1,
        )
    a = cells[step].astype(np.float64)
    b = cells[step + 1].astype(np.float64)
    t = (piece + fraction) / pieces
    position = (float(a[0] + t * (b[0] - a[0])), float(a[1] + t * (b[1] - a[1])))
    if kind == _PARTIAL:
        return step_result(
            distance,
            limit,
            start_slowness,
            vmax,
            position,
            reached=False,
            cells_passed=step + int(piece == pieces - 1),
            constant=step == 0 and piece == 0,
        )
    cell = _piece_cell(cells[step], cells[step + 1], piece, pieces)
    squeeze = np.isfinite(grid.lut[grid.codes[cell]])
    return step_result(
        distance,
        limit,
        start_slowness,
        vmax,
        position,
        reached=False,
        blocked_cell=cell,
        reason=DIAGONAL_SQUEEZE if squeeze else NO_GO_CELL,
        cells_passed=step,
    )


def _piece_cell(a, b, piece: int, pieces: int) -> tuple[int, int]:
    ra, ca, rb, cb = int(a[0]), int(a[1]), int(b[0]), int(b[1])
    if pieces == 2:
        return (rb, cb) if piece else (ra, ca)
    if abs(cb - ca) == 2:
        mid = ca + (cb - ca) // 2
        return [(ra, ca), (ra, mid), (rb, mid), (rb, cb)][piece]
    mid = ra + (rb - ra) // 2
    return [(ra, ca), (mid, ca), (mid, cb), (rb, cb)][piece]


@numba.njit(cache=True, nogil=True)
def _walk_pieces(
    cells, codes, lut, lengths, vmax, limit, corner_cutting
):  # pragma: no cover - compiled
    """``(kind, distance, time used, step, piece, pieces, fraction through the piece)``.

    Each step is walked in equal pieces through the cells its segment crosses: two for
    a king's move, four for a knight's (``lengths`` per step, planar or 3-D); a piece in
    NO-GO (or the second half of a diagonal squeeze) stops the unit where it would begin.
    """
    clock = 0.0
    distance = 0.0
    piece_r = np.empty(4, dtype=np.int64)
    piece_c = np.empty(4, dtype=np.int64)
    for i in range(cells.shape[0] - 1):
        ra, ca = cells[i, 0], cells[i, 1]
        rb, cb = cells[i + 1, 0], cells[i + 1, 1]
        dr, dc = rb - ra, cb - ca
        n = 2
        piece_r[0], piece_c[0] = ra, ca
        if dc == 2 or dc == -2:
            n = 4
            piece_r[1], piece_c[1] = ra, ca + dc // 2
            piece_r[2], piece_c[2] = rb, ca + dc // 2
        elif dr == 2 or dr == -2:
            n = 4
            piece_r[1], piece_c[1] = ra + dr // 2, ca
            piece_r[2], piece_c[2] = ra + dr // 2, cb
        piece_r[n - 1], piece_c[n - 1] = rb, cb
        squeeze = (
            n == 2
            and not corner_cutting
            and ra != rb
            and ca != cb
            and lut[codes[rb, ca]] == np.inf
            and lut[codes[ra, cb]] == np.inf
        )
        part = lengths[i] / n
        for j in range(n):
            sj = lut[codes[piece_r[j], piece_c[j]]]
            if sj == np.inf or (squeeze and j == 1):
                return _BLOCKED, distance, limit, i, j, n, 0.0
            need = part * sj / vmax
            if clock + need > limit:
                fraction = (limit - clock) / need
                return _PARTIAL, distance + fraction * part, limit, i, j, n, fraction
            clock += need
            distance += part
    return _REACHED, distance, clock, 0, 0, 2, 0.0


def _position(cells: np.ndarray, half: int, fraction: float) -> tuple[float, float]:
    """Fractional cell indices at ``fraction`` through half-step number ``half``."""
    step, second = divmod(half, 2)
    ra, ca = float(cells[step, 0]), float(cells[step, 1])
    rb, cb = float(cells[step + 1, 0]), float(cells[step + 1, 1])
    t = (second + fraction) / 2.0
    return (ra + t * (rb - ra), ca + t * (cb - ca))


def step_result(
    distance,
    time_used,
    start_slowness,
    vmax,
    position,
    *,
    reached,
    blocked_cell=None,
    reason=None,
    cells_passed=0,
    constant=False,
) -> TimeStep:
    if time_used > 0 and not constant:
        mean_speed = distance / time_used
    else:
        mean_speed = vmax / start_slowness
    speed_factor = min(max(mean_speed / vmax, 0.0), 1.0)
    return TimeStep(
        resistance=1.0 - speed_factor,
        speed_factor=speed_factor,
        mean_speed_mps=mean_speed,
        distance_m=distance,
        time_s=float(time_used),
        position=position,
        reached_destination=reached,
        blocked=blocked_cell is not None,
        blocked_cell=blocked_cell,
        blocked_reason=reason,
        cells_passed=cells_passed,
    )


def stuck_at(position, cell, time_step_s: float) -> TimeStep:
    """The step of a unit standing at ``position`` in the NO-GO cell ``cell``: it does
    not move (resistance 1)."""
    return TimeStep(
        resistance=1.0,
        speed_factor=0.0,
        mean_speed_mps=0.0,
        distance_m=0.0,
        time_s=float(time_step_s),
        position=(float(position[0]), float(position[1])),
        reached_destination=False,
        blocked=True,
        blocked_cell=(int(cell[0]), int(cell[1])),
        blocked_reason=NO_GO_CELL,
        cells_passed=0,
    )
