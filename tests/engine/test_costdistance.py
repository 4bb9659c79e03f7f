"""Cost-distance rasters: hand-checked cases, and hypothesis against two references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from skimage.graph import MCP_Geometric

from service.engine.costdistance import DIRECTION_CODES, SOURCE, UNREACHED, cost_distance
from service.engine.reference import reference_cost_distance

INF = math.inf


@st.composite
def rasters(draw, max_side=12):
    rows = draw(st.integers(1, max_side))
    cols = draw(st.integers(1, max_side))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    s = 1.0 / (1.0 - rng.integers(0, 90, size=(rows, cols)) / 90.0)
    share = draw(st.sampled_from([0.0, 0.2, 0.4]))
    s[rng.random((rows, cols)) < share] = INF
    res = draw(st.sampled_from([(1.0, 1.0), (10.0, 10.0), (20.0, 10.0), (0.5, 3.0)]))
    count = draw(st.integers(1, 3))
    sources = [(int(rng.integers(rows)), int(rng.integers(cols))) for _ in range(count)]
    return s, res, sources


def test_corridor_and_back_links():
    s = np.full((3, 5), 10.0)
    s[1, :] = 1.0
    cost, back = cost_distance(s, [(1, 0)])
    assert cost[1].tolist() == pytest.approx([0, 1, 2, 3, 4])
    assert back[1].tolist() == [SOURCE, 5, 5, 5, 5]  # all point west, toward the source
    assert cost[0, 0] == pytest.approx(5.5)
    assert back[0, 0] == 3  # straight south to the source


def test_wall_leaves_cells_unreached():
    s = np.ones((4, 4))
    s[:, 2] = INF
    cost, back = cost_distance(s, [(0, 0)])
    assert np.isinf(cost[:, 2:]).all() and (back[:, 2:] == UNREACHED).all()


def test_diagonal_squeeze_is_closed_unless_corner_cutting():
    s = np.ones((2, 2))
    s[0, 1] = s[1, 0] = INF
    assert np.isinf(cost_distance(s, [(0, 0)])[0][1, 1])
    assert cost_distance(s, [(0, 0)], corner_cutting=True)[0][1, 1] == pytest.approx(2**0.5)


def test_max_cost_cuts_off():
    s = np.ones((1, 10))
    cost, back = cost_distance(s, [(0, 0)], sampling=(10.0, 10.0), max_cost=35.0)
    assert cost[0, :4].tolist() == [0, 10, 20, 30]
    assert np.isinf(cost[0, 4:]).all() and (back[0, 4:] == UNREACHED).all()


def test_bad_sources_are_refused():
    with pytest.raises(ValueError, match="at least one"):
        cost_distance(np.ones((2, 2)), [])
    with pytest.raises(ValueError, match="outside"):
        cost_distance(np.ones((2, 2)), [(2, 0)])
    with pytest.raises(ValueError, match="max_cost"):
        cost_distance(np.ones((2, 2)), [(0, 0)], max_cost=-1.0)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rasters(), st.booleans())
def test_equals_reference_dijkstra(case, corner_cutting):
    s, res, sources = case
    cost, back = cost_distance(s, sources, res, corner_cutting)
    expected = np.array(reference_cost_distance(s, sources, res, corner_cutting))
    assert (np.isinf(cost) == np.isinf(expected)).all()
    finite = np.isfinite(expected)
    np.testing.assert_allclose(cost[finite], expected[finite], rtol=1e-9, atol=1e-12)
    # Every back-link leads one step to a cell whose cost explains this one's.
    for r, c in zip(*np.nonzero(finite)):
        if back[r, c] == SOURCE:
            assert cost[r, c] == 0.0
            continue
        dr, dc = DIRECTION_CODES[int(back[r, c])]
        step = math.hypot(dr * res[0], dc * res[1]) * (s[r, c] + s[r + dr, c + dc]) / 2
        assert cost[r, c] == pytest.approx(cost[r + dr, c + dc] + step, rel=1e-9, abs=1e-12)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rasters())
def test_equals_skimage_find_costs_with_corner_cutting(case):
    s, res, sources = case
    passable = [p for p in sources if np.isfinite(s[p])]
    cost, _ = cost_distance(s, sources, res, corner_cutting=True)
    if not passable:
        assert np.isinf(cost).all()
        return
    expected, _ = MCP_Geometric(s, fully_connected=True, sampling=res).find_costs(passable)
    finite = np.isfinite(s)
    np.testing.assert_allclose(
        cost[finite & np.isfinite(cost)],
        expected[finite & np.isfinite(cost)],
        rtol=1e-9,
        atol=1e-12,
    )
    assert np.isinf(expected[finite & np.isinf(cost)]).all()


@settings(max_examples=60, deadline=None)
@given(rasters(), st.floats(0.0, 200.0))
def test_max_cost_keeps_exactly_the_cheap_cells(case, max_cost):
    s, res, sources = case
    full, _ = cost_distance(s, sources, res)
    cut, back = cost_distance(s, sources, res, max_cost=max_cost)
    keep = full <= max_cost
    assert (np.isfinite(cut) == keep).all()
    np.testing.assert_array_equal(cut[keep], full[keep])
    assert (back[~keep] == UNREACHED).all()
