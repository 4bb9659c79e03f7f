"""16-neighbour routing and walking: hand-checked cases, hypothesis against the references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.engine.grid import grid_from_slowness
from service.engine.knight import crossed_cells, find_path16
from service.engine.reference import (
    path_cost,
    reference_least_cost,
    reference_least_cost16,
    reference_time_step16,
)
from service.engine.resistance import time_step_walk
from service.errors import NoRoute

INF = math.inf


def route16(s, start, dest, res=(1.0, 1.0), corner_cutting=False):
    return find_path16(grid_from_slowness(s), start, dest, res, corner_cutting)


def test_knight_move_costs_the_mean_of_four_cells():
    s = np.array([[1.0, 2.0, 9.0], [9.0, 3.0, 4.0]])
    found = route16(s, (0, 0), (1, 2))
    assert found.cells.tolist() == [[0, 0], [1, 2]]
    assert found.cost == pytest.approx(math.sqrt(5) * (1 + 2 + 3 + 4) / 4)


def test_knight_move_blocked_by_a_crossed_no_go_cell():
    s = np.ones((2, 3))
    s[0, 1] = INF
    found = route16(s, (0, 0), (1, 2))
    assert found.cells.tolist() != [[0, 0], [1, 2]]
    assert found.cost == pytest.approx(reference_least_cost16(s, (0, 0), (1, 2)))


def test_non_square_pixels_knight_length():
    found = route16(np.ones((3, 2)), (0, 0), (2, 1), res=(20.0, 10.0))
    assert found.cells.tolist() == [[0, 0], [2, 1]]
    assert found.cost == pytest.approx(math.hypot(40.0, 10.0))


def test_closed_off_is_no_route():
    s = np.ones((5, 5))
    s[:, 2] = INF
    with pytest.raises(NoRoute):
        route16(s, (0, 0), (0, 4))


def test_crossed_cells_all_directions():
    for dr, dc in [(1, 2), (-1, 2), (1, -2), (-1, -2), (2, 1), (2, -1), (-2, 1), (-2, -1)]:
        c1, c2 = crossed_cells(5, 5, 5 + dr, 5 + dc)
        # each crossed cell is a king's move from its neighbours along the segment
        chain = [(5, 5), c1, c2, (5 + dr, 5 + dc)]
        assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(chain, chain[1:]))


@st.composite
def rasters(draw, max_side=12):
    rows, cols = draw(st.integers(1, max_side)), draw(st.integers(1, max_side))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    s = 1.0 / (1.0 - rng.integers(0, 90, size=(rows, cols)) / 90.0)
    s[rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.15, 0.35]))] = INF
    res = draw(st.sampled_from([(1.0, 1.0), (10.0, 10.0), (20.0, 10.0), (0.5, 3.0)]))
    start = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    dest = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    s[start] = s[dest] = 1.0
    return s, res, start, dest


def cost16_of(cells, s, res):
    """A 16-neighbour path's cost by the reference's own rule."""
    total = 0.0
    for (ra, ca), (rb, cb) in zip(cells[:-1].tolist(), cells[1:].tolist()):
        if abs(rb - ra) <= 1 and abs(cb - ca) <= 1:
            total += path_cost(np.array([[ra, ca], [rb, cb]]), s, res)
            continue
        c1, c2 = crossed_cells(ra, ca, rb, cb)
        assert np.isfinite([s[c1], s[c2]]).all()
        length = math.hypot((rb - ra) * res[0], (cb - ca) * res[1])
        total += length * (s[ra, ca] + s[c1] + s[c2] + s[rb, cb]) / 4
    return total


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rasters(), st.booleans())
def test_equals_reference_dijkstra_16(case, corner_cutting):
    s, res, start, dest = case
    expected = reference_least_cost16(s, start, dest, res, corner_cutting)
    if math.isinf(expected):
        with pytest.raises(NoRoute):
            route16(s, start, dest, res, corner_cutting)
        return
    found = route16(s, start, dest, res, corner_cutting)
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert cost16_of(found.cells, s, res) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # more moves can only help
    assert expected <= reference_least_cost(s, start, dest, res, corner_cutting) + 1e-9


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rasters(), st.floats(0.0, 400.0), st.booleans())
def test_walk_with_knight_steps_equals_reference(case, time_step, corner_cutting):
    s, res, start, dest = case
    rng = np.random.default_rng(int(time_step * 1000))
    # a random 16-neighbour walk (NO-GO cells and squeezes included) from the start
    cells = [start]
    moves = [(-1, 0), (1, 0), (0, -1), (0, 1), (1, 1), (-1, -1), (1, 2), (-2, 1), (2, -1), (-1, -2)]
    for _ in range(8):
        dr, dc = moves[rng.integers(len(moves))]
        r, c = cells[-1][0] + dr, cells[-1][1] + dc
        if 0 <= r < s.shape[0] and 0 <= c < s.shape[1]:
            cells.append((r, c))
    cells = np.array(cells)
    step = time_step_walk(cells, s, res, 1.5, time_step, corner_cutting)
    distance, time_used, blocked, reached = reference_time_step16(
        cells, s, res, 1.5, time_step, corner_cutting
    )
    assert step.distance_m == pytest.approx(distance, rel=1e-9, abs=1e-9)
    assert step.time_s == pytest.approx(time_used, rel=1e-9, abs=1e-9)
    assert (step.blocked, step.reached_destination) == (blocked, reached)
