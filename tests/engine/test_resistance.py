"""The time-step walk: DESIGN.md's degenerate cases by hand, and a plain loop as reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from service.engine.line import straight_line_cells
from service.engine.reference import reference_time_step
from service.engine.resistance import DIAGONAL_SQUEEZE, NO_GO_CELL, time_step_walk

INF = math.inf


def row_path(n: int) -> np.ndarray:
    return np.column_stack((np.zeros(n, int), np.arange(n)))


def test_uniform_go_ground_has_no_resistance():
    s = np.ones((1, 20))
    step = time_step_walk(row_path(20), s, (10.0, 10.0), 2.0, 30.0)
    assert step.distance_m == pytest.approx(60.0)
    assert step.resistance == pytest.approx(0.0, abs=1e-12)
    assert step.position == pytest.approx((0.0, 6.0))
    assert not step.reached_destination and not step.blocked


def test_interpolates_inside_the_last_transition():
    # Cell 0 at r=0 (speed 2), cell 1 at r=0.5 (speed 1): 5 m at 2 m/s then 5 m at 1 m/s.
    s = np.array([[1.0, 2.0, 2.0]])
    step = time_step_walk(row_path(3), s, (10.0, 10.0), 2.0, 4.0)
    # 2.5 s for the first half, then 1.5 s at 1 m/s: 5 + 1.5 m.
    assert step.distance_m == pytest.approx(6.5)
    assert step.speed_factor == pytest.approx(6.5 / 4.0 / 2.0)
    assert step.resistance == pytest.approx(1 - step.speed_factor)
    assert step.position == pytest.approx((0.0, 0.65))


def test_no_go_stops_at_the_shared_edge():
    s = np.array([[1.0, 1.0, INF, 1.0]])
    step = time_step_walk(row_path(4), s, (10.0, 10.0), 1.0, 60.0)
    assert step.blocked and step.blocked_cell == (0, 2)
    assert step.blocked_reason == NO_GO_CELL
    assert step.distance_m == pytest.approx(15.0)
    assert step.time_s == 60.0
    assert step.position == pytest.approx((0.0, 1.5))
    assert step.speed_factor == pytest.approx(15.0 / 60.0)


def test_diagonal_squeeze_stops_unless_corner_cutting():
    s = np.ones((2, 2))
    s[0, 1] = s[1, 0] = INF
    cells = np.array([[0, 0], [1, 1]])
    step = time_step_walk(cells, s, (1.0, 1.0), 1.0, 10.0)
    assert step.blocked and step.blocked_reason == DIAGONAL_SQUEEZE
    assert step.distance_m == pytest.approx(math.sqrt(2) / 2)
    free = time_step_walk(cells, s, (1.0, 1.0), 1.0, 10.0, corner_cutting=True)
    assert free.reached_destination and not free.blocked


def test_start_in_no_go_is_full_resistance():
    s = np.array([[INF, 1.0]])
    step = time_step_walk(row_path(2), s, (1.0, 1.0), 3.0, 60.0)
    assert step.resistance == 1.0 and step.blocked and step.distance_m == 0.0


@pytest.mark.parametrize("time_step_s", [0.0, 60.0])
def test_same_cell_or_zero_time_gives_cell_factor(time_step_s):
    s = np.array([[4.0, 1.0]])  # r = 0.75 at the start
    same = time_step_walk(np.array([[0, 0]]), s, (1.0, 1.0), 2.0, time_step_s)
    assert same.distance_m == 0.0 and same.speed_factor == pytest.approx(0.25)
    assert same.reached_destination
    zero = time_step_walk(row_path(2), s, (1.0, 1.0), 2.0, 0.0)
    assert zero.distance_m == 0.0 and zero.speed_factor == pytest.approx(0.25)


def test_tiny_time_step_keeps_the_start_cell_factor():
    # 5e-324 s: distance / time would be rounding noise; the unit is still in its cell.
    s = np.array([[1.875, 2.0]])
    step = time_step_walk(row_path(2), s, (1.0, 1.0), 3.0, 5e-324)
    assert step.speed_factor == pytest.approx(1 / 1.875, rel=1e-12)
    assert step.distance_m >= 0.0 and not step.reached_destination


def test_path_ending_early_uses_less_time():
    s = np.ones((1, 3))
    step = time_step_walk(row_path(3), s, (10.0, 10.0), 2.0, 60.0)
    assert step.reached_destination and step.time_s == pytest.approx(10.0)
    assert step.mean_speed_mps == pytest.approx(2.0)


@pytest.mark.parametrize(("vmax", "t"), [(0.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (math.nan, 1.0)])
def test_bad_arguments_raise(vmax, t):
    with pytest.raises(ValueError):
        time_step_walk(row_path(2), np.ones((1, 2)), (1.0, 1.0), vmax, t)


@st.composite
def walks(draw):
    rows, cols = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    values = rng.integers(0, 90, size=(rows, cols)).astype(float)
    values[rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.1, 0.4]))] = 90
    s = 1.0 / (1.0 - values / 90.0 + (values >= 90) * 1.0)
    s[values >= 90] = INF
    a = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    b = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    res = draw(st.sampled_from([(1.0, 1.0), (50.0, 50.0), (20.0, 10.0)]))
    vmax = draw(st.floats(0.1, 30.0))
    t = draw(st.floats(0.0, 2000.0, allow_subnormal=False))
    return straight_line_cells(a, b), s, res, vmax, t


@settings(max_examples=400, deadline=None)
@given(walks(), st.booleans())
def test_walk_equals_plain_loop(case, corner_cutting):
    cells, s, res, vmax, t = case
    step = time_step_walk(cells, s, res, vmax, t, corner_cutting)
    distance, time_used, blocked, reached = reference_time_step(
        cells, s, res, vmax, t, corner_cutting
    )
    assert step.distance_m == pytest.approx(distance, rel=1e-9, abs=1e-9)
    assert step.time_s == pytest.approx(time_used, rel=1e-9, abs=1e-9)
    assert step.blocked == blocked and step.reached_destination == reached
    assert 0.0 <= step.speed_factor <= 1.0
    assert step.resistance == pytest.approx(1.0 - step.speed_factor)
    if time_used > 1e-6:  # below that, distance / time is dominated by rounding
        assert step.speed_factor == pytest.approx(distance / time_used / vmax, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("tiny", [5e-324, 1e-310, 1e-12])
def test_tiny_time_step_gives_the_start_cells_factor(tiny):
    s = np.array([[4.0, 1.0, 1.0]])  # r = 0.75 at the start
    step = time_step_walk(row_path(3), s, (10.0, 10.0), 4.0, tiny)
    assert step.speed_factor == pytest.approx(0.25)
    assert step.time_s == tiny and not step.reached_destination
