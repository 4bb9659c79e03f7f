"""Way points: RDP by hand, and no leg across NO-GO on random rasters."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from service.engine.line import blocked_steps, straight_line_cells
from service.engine.reference import reference_rdp
from service.engine.route import least_cost_path
from service.engine.waypoints import safe_waypoints, simplify


def test_straight_run_collapses_to_its_ends():
    xy = np.column_stack((np.arange(10.0), np.zeros(10)))
    assert simplify(xy, 0.1).tolist() == [0, 9]


def test_corner_is_kept():
    xy = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]], float)
    assert simplify(xy, 0.1).tolist() == [0, 2, 4]


def test_zero_epsilon_keeps_every_bend():
    xy = np.array([[0, 0], [1, 1], [2, 0], [3, 1]], float)
    assert simplify(xy, 0.0).tolist() == [0, 1, 2, 3]


def test_short_paths_are_kept_whole():
    assert simplify(np.zeros((1, 2)), 5.0).tolist() == [0]
    assert simplify(np.zeros((2, 2)), 5.0).tolist() == [0, 1]


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.floats(0.0, 30.0))
def test_simplify_equals_the_textbook_recursion(seed, n, epsilon):
    rng = np.random.default_rng(seed)
    xy = np.cumsum(rng.normal(0, 10, size=(n, 2)), axis=0)
    assert simplify(xy, epsilon).tolist() == reference_rdp(xy.tolist(), epsilon)


def test_leg_that_would_cut_a_no_go_corner_is_split():
    # An L around a NO-GO block: RDP with a huge epsilon would cut across it.
    no_go = np.zeros((5, 5), bool)
    no_go[1:4, 1:4] = True
    cells = np.array([[0, 0], [0, 1], [0, 2], [0, 3], [0, 4], [1, 4], [2, 4], [3, 4], [4, 4]])
    xy = cells[:, ::-1].astype(float)
    keep = safe_waypoints(cells, xy, 100.0, no_go)
    assert keep[0] == 0 and keep[-1] == len(cells) - 1
    assert 4 in keep.tolist()


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 200.0), st.booleans())
def test_no_leg_crosses_no_go(seed, epsilon, corner_cutting):
    rng = np.random.default_rng(seed)
    rows, cols = rng.integers(2, 16, size=2)
    no_go = rng.random((rows, cols)) < 0.3
    no_go[0, 0] = no_go[-1, -1] = False
    s = np.where(no_go, math.inf, 1.0 + rng.random((rows, cols)) * 5)
    try:
        cells, _ = least_cost_path(s, (0, 0), (rows - 1, cols - 1), (10.0, 10.0), corner_cutting)
    except ValueError:
        return
    xy = np.column_stack((cells[:, 1] * 10.0 + 5, cells[:, 0] * -10.0 - 5))
    keep = safe_waypoints(cells, xy, epsilon, no_go, corner_cutting)
    assert keep[0] == 0 and keep[-1] == len(cells) - 1
    assert np.all(np.diff(keep) > 0)
    for i, j in zip(keep[:-1], keep[1:]):
        line = straight_line_cells(tuple(cells[i]), tuple(cells[j]))
        assert not no_go[line[:, 0], line[:, 1]].any()
        assert not blocked_steps(line, no_go, corner_cutting).any()
