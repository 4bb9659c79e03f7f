"""Landmark bounds for 16-neighbour and slope-true searches (:func:`~.potentials.move_bounds`).

The 8-neighbour tables, scaled by :func:`~.potentials.knight_scale` for knight's moves, must
be consistent on every move of those graphs, and the searches that use them must stay
equal to the plain references: random rasters with NO-GO specks, walls, diagonal chains
and mazes, non-square pixels, heights (some NaN, some steep), both corner modes, exact
points anywhere, 1 to 8 landmarks (dense or compact tables; more than the
search consults, :data:`~.potentials.ACTIVE_LANDMARKS`, up to 8).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.engine import astar
from service.engine.grid import grid_from_slowness
from service.engine.knight import DC, DR, crossed_cells, find_path16, find_path16_points
from service.engine.landmarks import build_landmarks
from service.engine.potentials import knight_scale, move_bounds
from service.engine.reference import reference_least_cost16
from service.engine.reference_points import reference_point_route
from service.engine.reference_slope import reference_slope_route
from service.engine.slope_points import find_path_slope_points
from service.errors import NoRoute
from tests.engine.test_alt import labels_of
from tests.engine.test_knight import rasters
from tests.engine.test_slope_points import point_in, rel, worlds

PROPS = settings(
    max_examples=int(os.environ.get("PROPS_EXAMPLES", "150")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


def tables_of(s, sampling, count, compact=None):
    marks = build_landmarks(
        grid_from_slowness(s), sampling, labels_of(s), count, 1, compact=compact
    )
    return astar.NO_BOUNDS if marks is None else marks.bounds


def move_cost(s, z, sampling, u, k, corner_cutting):
    """Move ``k`` from cell ``u`` by the model's rule (``inf`` if blocked; ``None`` off the
    grid): king's moves charge their two cells, knight's moves their four."""
    rows, cols = s.shape
    v = (u[0] + int(DR[k]), u[1] + int(DC[k]))
    if not (0 <= v[0] < rows and 0 <= v[1] < cols):
        return None
    length = math.hypot(DR[k] * sampling[0], DC[k] * sampling[1])
    if z is not None and not math.isnan(z[v] - z[u]):
        length = math.hypot(length, float(z[v]) - float(z[u]))
    if k < 8:
        if k >= 4 and not corner_cutting and np.isinf(s[u[0], v[1]]) and np.isinf(s[v[0], u[1]]):
            return math.inf
        return length * (s[u] + s[v]) / 2
    c1, c2 = crossed_cells(*u, *v)
    return length * (s[u] + s[c1] + s[c2] + s[v]) / 4


def test_unscaled_tables_overstate_a_knights_move():
    """On uniform ground an 8-neighbour distance to (1, 2) is 1 + sqrt 2 = 2.414, more than
    the knight's move of sqrt 5 = 2.236: the tables must be scaled, by sqrt 5 / 2.414."""
    s = np.ones((2, 3))
    tables, row_of = tables_of(s, (1.0, 1.0), 4, compact=False)
    jumps = [abs(float(tables[0, k]) - float(tables[5, k])) for k in range(tables.shape[1])]
    assert max(jumps) > math.sqrt(5)
    assert max(jumps) * knight_scale((1.0, 1.0)) <= math.sqrt(5)
    assert knight_scale((1.0, 1.0)) == pytest.approx(math.sqrt(5) / (1 + math.sqrt(2)))


@PROPS
@given(worlds(max_side=8), st.booleans(), st.integers(1, 6), st.booleans())
def test_scaled_tables_are_consistent_on_every_move(world, cut, count, slope):
    """``c * |F(u) - F(v)| <= cost(u -> v)`` on each of the 16 moves (3-D with ``slope``)."""
    s, z, sampling = world
    tables, row_of = tables_of(s, sampling, count)
    scale = knight_scale(sampling)
    rows, cols = s.shape
    for u in np.argwhere(np.isfinite(s)):
        u = (int(u[0]), int(u[1]))
        for k in range(16):
            cost = move_cost(s, z if slope else None, sampling, u, k, cut)
            if cost is None or math.isinf(cost):
                continue
            v = (u[0] + int(DR[k]), u[1] + int(DC[k]))
            ru, rv = (x[0] * cols + x[1] for x in (u, v))
            if row_of.size:
                ru, rv = int(row_of[ru]), int(row_of[rv])
                if ru < 0 or rv < 0:
                    continue
            gap = np.abs(tables[ru].astype(np.float64) - tables[rv].astype(np.float64))
            assert (gap * scale <= cost * (1 + 1e-12)).all(), (u, k, gap.max(), cost)


@PROPS
@given(rasters(max_side=12), st.booleans(), st.integers(1, 8), st.booleans())
def test_cells_16_with_landmarks_equal_the_reference(case, cut, count, compact):
    s, res, start, dest = case
    bounds = tables_of(s, res, count, compact)
    expected = reference_least_cost16(s, start, dest, res, cut)
    grid = grid_from_slowness(s)
    ws = astar.Workspace(s.size)
    args = (grid, start, dest, res, cut)
    if math.isinf(expected):
        with pytest.raises(NoRoute):
            find_path16(*args, bounds=bounds, workspace=ws)
        return
    found = find_path16(*args, bounds=bounds, workspace=ws)
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    again = find_path16(*args, workspace=ws)  # the same workspace, no landmarks
    assert again.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)


@PROPS
@given(worlds(max_side=8), st.data(), st.booleans(), st.integers(1, 8))
def test_points_16_with_landmarks_equal_the_reference(world, data, cut, count):
    s, _, sampling = world
    p, q = point_in(data.draw, s.shape, s), point_in(data.draw, s.shape, s)
    bounds = tables_of(s, sampling, count)
    expected = reference_point_route(s, p, q, sampling, cut, neighbours=16)
    grid = grid_from_slowness(s)
    if math.isinf(expected):
        with pytest.raises(NoRoute):
            find_path16_points(grid, p, q, sampling, cut, bounds)
        return
    found = find_path16_points(grid, p, q, sampling, cut, bounds, astar.Workspace(s.size))
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)


@PROPS
@given(worlds(max_side=7), st.data(), st.booleans(), st.integers(1, 6), st.sampled_from([8, 16]))
def test_slope_with_landmarks_equals_the_reference(world, data, cut, count, neighbours):
    s, z, sampling = world
    p, q = point_in(data.draw, s.shape, s), point_in(data.draw, s.shape, s)
    bounds = tables_of(s, sampling, count)
    expected = reference_slope_route(s, z, p, q, sampling, cut, neighbours)
    grid = grid_from_slowness(s)
    if math.isinf(expected):
        with pytest.raises(NoRoute):
            find_path_slope_points(grid, z, p, q, sampling, cut, neighbours, bounds)
        return
    found = find_path_slope_points(grid, z, p, q, sampling, cut, neighbours, bounds)
    assert found.cost == pytest.approx(expected, rel=rel(p, q), abs=1e-12)


def _open_field(side=60):
    """Uniform ground with a NO-GO wall across, open at one end: the Euclidean bound
    aims at the wall, the landmarks know the way round."""
    s = np.ones((side, side))
    s[side // 2, : side - 3] = np.inf
    return s


@pytest.mark.parametrize("neighbours, slope", [(16, False), (8, True), (16, True)])
def test_landmarks_cut_the_search(neighbours, slope):
    s = _open_field()
    z = (np.add.outer(np.arange(60), np.arange(60)) * 0.3).astype(np.float32)
    grid, sampling = grid_from_slowness(s), (10.0, 10.0)
    bounds = tables_of(s, sampling, 8)
    p, q = (5.2, 4.9), (55.0, 3.3)

    def search(b):
        if slope:
            return find_path_slope_points(grid, z, p, q, sampling, False, neighbours, b)
        return find_path16_points(grid, p, q, sampling, False, b)

    plain, bounded = search(astar.NO_BOUNDS), search(bounds)
    assert bounded.cost == pytest.approx(plain.cost, rel=1e-12)
    assert bounded.expanded < 0.6 * plain.expanded, (bounded.expanded, plain.expanded)


def test_active_landmarks_are_the_strongest_at_the_start():
    s = _open_field(30)
    sampling = (1.0, 1.0)
    tables, row_of = bounds = tables_of(s, sampling, 8, compact=False)
    aim, start = 29 * 30 + 1, 2 * 30 + 1
    target = np.array([aim])
    _, _, active, tt, dk, lscale = move_bounds(
        bounds, aim, target, np.zeros(1), sampling, 16, [start], 3
    )
    strength = np.abs(tables[aim].astype(np.float64) - tables[start])
    assert sorted(active.tolist()) == sorted(np.argsort(-strength, kind="stable")[:3].tolist())
    assert lscale == knight_scale(sampling)
    assert tt.tolist() == tables[aim, active].astype(np.float64).tolist()
    assert (dk == 0).all()  # the target is a centre
    none = move_bounds(astar.NO_BOUNDS, aim, target, np.zeros(1), sampling, 16, [start])
    assert none[2].size == 0
    assert move_bounds(bounds, aim, target, np.zeros(1), sampling, 8, [start])[5] == 1.0
