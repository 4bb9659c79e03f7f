"""Least-cost path: hand-checked cases, and hypothesis against the references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from skimage.graph import MCP_Geometric, route_through_array

from service.engine.line import blocked_steps
from service.engine.reference import path_cost, reference_least_cost
from service.engine.route import least_cost_path, path_length
from service.errors import NoRoute

INF = math.inf


def slowness_of(values: np.ndarray, max_cost: int = 90) -> np.ndarray:
    r = values.astype(float) / max_cost
    with np.errstate(divide="ignore"):
        s = 1.0 / (1.0 - r)
    s[values >= max_cost] = INF
    return s


def test_corridor_is_taken():
    s = np.full((5, 9), 10.0)
    s[2, :] = 1.0
    cells, cost = least_cost_path(s, (2, 0), (2, 8))
    assert cells[:, 0].tolist() == [2] * 9
    assert cost == pytest.approx(8.0, rel=1e-12)


def test_wall_with_gap_forces_detour():
    s = np.ones((5, 5))
    s[:, 2] = INF
    s[4, 2] = 1.0
    cells, cost = least_cost_path(s, (0, 0), (0, 4))
    assert (4, 2) in {tuple(c) for c in cells}
    assert cost == pytest.approx(reference_least_cost(s, (0, 0), (0, 4)), rel=1e-12)


def test_non_square_pixels():
    s = np.ones((3, 3))
    cells, cost = least_cost_path(s, (0, 0), (2, 0), sampling=(20.0, 10.0))
    assert cost == pytest.approx(40.0)
    _, diag = least_cost_path(s, (0, 0), (1, 1), sampling=(20.0, 10.0))
    assert diag == pytest.approx(math.hypot(20.0, 10.0))


def test_diagonal_squeeze_forbidden_by_default():
    s = np.ones((2, 2))
    s[0, 1] = s[1, 0] = INF
    with pytest.raises(NoRoute):
        least_cost_path(s, (0, 0), (1, 1))
    cells, cost = least_cost_path(s, (0, 0), (1, 1), corner_cutting=True)
    assert cells.tolist() == [[0, 0], [1, 1]]
    assert cost == pytest.approx(math.sqrt(2))


def test_same_cell_costs_nothing():
    cells, cost = least_cost_path(np.ones((3, 3)), (1, 1), (1, 1))
    assert cells.tolist() == [[1, 1]] and cost == 0.0


def test_matches_skimage_doc_example():
    a = np.array([[1, 2, 3], [4, 5, 6], [7, 8, 9]], float)
    cells, cost = least_cost_path(a, (0, 0), (2, 2), corner_cutting=True)
    ref_path, ref_cost = route_through_array(
        a, (0, 0), (2, 2), fully_connected=True, geometric=True
    )
    assert cost == pytest.approx(float(ref_cost), rel=1e-12)
    assert [tuple(c) for c in cells] == [tuple(p) for p in ref_path]


# -- property tests -------------------------------------------------------------------


@st.composite
def rasters(draw, max_side=14):
    rows = draw(st.integers(1, max_side))
    cols = draw(st.integers(1, max_side))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    kind = draw(st.sampled_from(["random", "walls", "diagonal", "maze"]))
    values = rng.integers(0, 90, size=(rows, cols))
    share = draw(st.sampled_from([0.0, 0.1, 0.3, 0.5]))
    values[rng.random((rows, cols)) < share] = 90
    if kind == "walls" and cols > 2:
        values[:, rng.integers(1, cols - 1)] = 90
        values[rng.integers(0, rows), rng.integers(0, cols)] = 0
    elif kind == "diagonal":
        for i in range(min(rows, cols)):
            values[i, min(rows, cols) - 1 - i] = 90
    elif kind == "maze":
        values[::2, 1::2] = 90
    res = draw(st.sampled_from([(1.0, 1.0), (10.0, 10.0), (20.0, 10.0), (0.5, 3.0)]))
    start = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    dest = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
    values[start] = min(values[start], 89)
    values[dest] = min(values[dest], 89)
    return slowness_of(values), start, dest, res


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rasters(), st.booleans())
def test_cost_equals_reference_dijkstra(case, corner_cutting):
    s, start, dest, res = case
    expected = reference_least_cost(s, start, dest, res, corner_cutting)
    if math.isinf(expected):
        with pytest.raises(NoRoute):
            least_cost_path(s, start, dest, res, corner_cutting)
        return
    cells, cost = least_cost_path(s, start, dest, res, corner_cutting)
    assert cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # The path is real: starts and ends right, 8-connected, legal, and costs what it says.
    assert tuple(cells[0]) == start and tuple(cells[-1]) == dest
    assert np.abs(np.diff(cells, axis=0)).max(initial=1) <= 1
    assert not blocked_steps(cells, np.isinf(s), corner_cutting).any()
    assert path_cost(cells, s, res) == pytest.approx(cost, rel=1e-9, abs=1e-12)
    assert path_length(cells, res) <= cost + 1e-9


@settings(max_examples=200, deadline=None)
@given(rasters())
def test_corner_cutting_equals_route_through_array(case):
    s, start, dest, res = case
    if math.isinf(reference_least_cost(s, start, dest, res, True)):
        return
    _, cost = least_cost_path(s, start, dest, res, corner_cutting=True)
    # scikit-image cannot take inf; a huge finite cost never wins against a real route.
    finite = np.where(np.isinf(s), 1e12, s)
    if res == (1.0, 1.0):
        _, ref = route_through_array(finite, start, dest, fully_connected=True, geometric=True)
    else:  # route_through_array has no sampling; the class under it does
        costs, _ = MCP_Geometric(finite, fully_connected=True, sampling=res).find_costs(
            [start], [dest]
        )
        ref = costs[dest]
    if ref >= 1e11:
        return
    assert cost == pytest.approx(float(ref), rel=1e-9)
