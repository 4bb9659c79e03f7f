"""The time-step walk: how far a unit gets along a cell path in one time step.

Each step ``i -> j`` of length ``s`` is walked in two halves, the first at the speed
of cell ``i`` and the second at that of ``j`` (``v = vmax (1 - r) = vmax / slowness``),
so its time is ``s / (2 vmax) * (slowness_i + slowness_j)``. A step into NO-GO (or, by
default, a diagonal squeeze between two NO-GO cells) is walked up to the shared edge,
where the unit stops for the rest of the step. Then::

    mean_speed    = distance_covered / time_used
    speed_factor  = mean_speed / vmax
    resistance    = 1 - speed_factor
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.engine.line import blocked_steps, step_lengths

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
    slowness: np.ndarray,
    sampling: tuple[float, float],
    max_speed_mps: float,
    time_step_s: float,
    corner_cutting: bool = False,
) -> TimeStep:
    """Walk ``cells`` for ``time_step_s`` seconds at top speed ``max_speed_mps``.

    Parameters
    ----------
    cells : (n, 2) int array
        The path, start cell first; consecutive cells are 8-neighbours.
    slowness : 2-D float array
        ``1 / (1 - r)`` per cell, ``inf`` on NO-GO.
    sampling : (res_y, res_x)
        Cell size in map units.
    max_speed_mps, time_step_s : float
        ``vmax > 0`` and ``T >= 0``.
    corner_cutting : bool
        If true, a diagonal step between two NO-GO cells is allowed.

    Raises
    ------
    ValueError
        If ``max_speed_mps <= 0``, ``time_step_s < 0`` or ``cells`` is empty.
    """
    if not max_speed_mps > 0 or not time_step_s >= 0 or len(cells) == 0:
        raise ValueError("need max_speed_mps > 0, time_step_s >= 0 and a non-empty path")
    start = (int(cells[0, 0]), int(cells[0, 1]))
    start_slowness = float(slowness[start])
    if not np.isfinite(start_slowness):
        return _stuck_at_start(start, time_step_s)
    no_go = np.isinf(slowness)
    steps = len(cells) - 1
    blocked = np.flatnonzero(blocked_steps(cells, no_go, corner_cutting))
    first_blocked = int(blocked[0]) if blocked.size else steps
    free = slice(0, first_blocked)
    # Half-steps: (time, length) of the first and second half of each free step,
    # then the first half of the blocked step, if any.
    halves_len = np.repeat(step_lengths(cells[: first_blocked + 1], sampling) / 2.0, 2)
    s_from = slowness[cells[:-1, 0], cells[:-1, 1]][free]
    s_to = slowness[cells[1:, 0], cells[1:, 1]][free]
    halves_slow = np.column_stack((s_from, s_to)).ravel()
    if first_blocked < steps:
        r, c = cells[first_blocked]
        half = step_lengths(cells[first_blocked : first_blocked + 2], sampling)[0] / 2.0
        halves_len = np.append(halves_len, half)
        halves_slow = np.append(halves_slow, slowness[r, c])
    halves_time = halves_len * halves_slow / max_speed_mps
    ends = np.cumsum(halves_time)
    total_time = float(ends[-1]) if ends.size else 0.0
    stopped = first_blocked < steps
    if total_time > time_step_s:
        k = int(np.searchsorted(ends, time_step_s, side="right"))
        before = float(ends[k - 1]) if k else 0.0
        fraction = (time_step_s - before) / halves_time[k]
        distance = float(halves_len[:k].sum() + fraction * halves_len[k])
        position = _position(cells, k, fraction)
        if k == 0:  # still in the start cell at its own speed: exact even for tiny steps
            return _result(0.0, 0.0, start_slowness, max_speed_mps, position, reached=False,
                           distance_m=distance, time_s=time_step_s)
        return _result(distance, time_step_s, start_slowness, max_speed_mps, position,
                       reached=False, cells_passed=(k + 1) // 2)
    distance = float(halves_len.sum())
    if stopped:
        rb, cb = (int(v) for v in cells[first_blocked + 1])
        reason = NO_GO_CELL if no_go[rb, cb] else DIAGONAL_SQUEEZE
        position = _position(cells, 2 * first_blocked, 1.0)
        return _result(distance, time_step_s, start_slowness, max_speed_mps, position,
                       reached=False, blocked_cell=(rb, cb), reason=reason,
                       cells_passed=first_blocked)
    end = (float(cells[-1, 0]), float(cells[-1, 1]))
    return _result(distance, total_time, start_slowness, max_speed_mps, end,
                   reached=True, cells_passed=steps)


def _position(cells: np.ndarray, half: int, fraction: float) -> tuple[float, float]:
    """Fractional cell indices at ``fraction`` through half-step number ``half``."""
    step, second = divmod(half, 2)
    a = cells[step].astype(np.float64)
    b = cells[step + 1].astype(np.float64)
    t = (second + fraction) / 2.0
    p = a + t * (b - a)
    return (float(p[0]), float(p[1]))


def _result(distance, time_used, start_slowness, vmax, position, *, reached,
            blocked_cell=None, reason=None, cells_passed=0, distance_m=None,
            time_s=None) -> TimeStep:
    """Build the answer; with ``time_used == 0`` the factor is the start cell's own.

    ``distance_m``/``time_s`` override what is reported when the speed was taken from
    the start cell (the unit never left it).
    """
    if time_used > 0:
        mean_speed = distance / time_used
    else:
        mean_speed = vmax / start_slowness
    speed_factor = min(max(mean_speed / vmax, 0.0), 1.0)
    return TimeStep(
        resistance=1.0 - speed_factor,
        speed_factor=speed_factor,
        mean_speed_mps=mean_speed,
        distance_m=distance if distance_m is None else distance_m,
        time_s=float(time_used if time_s is None else time_s),
        position=position,
        reached_destination=reached,
        blocked=blocked_cell is not None,
        blocked_cell=blocked_cell,
        blocked_reason=reason,
        cells_passed=cells_passed,
    )


def _stuck_at_start(start: tuple[int, int], time_step_s: float) -> TimeStep:
    return TimeStep(
        resistance=1.0, speed_factor=0.0, mean_speed_mps=0.0, distance_m=0.0,
        time_s=float(time_step_s), position=(float(start[0]), float(start[1])),
        reached_destination=False, blocked=True, blocked_cell=start,
        blocked_reason=NO_GO_CELL, cells_passed=0,
    )
