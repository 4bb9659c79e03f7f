"""Bidirectional ALT held equal to the plain reference Dijkstra, cells and points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.engine import astar, bidirectional, points
from service.engine.grid import grid_from_slowness
from service.engine.landmarks import build_landmarks
from service.engine.reference import path_cost, reference_least_cost
from service.engine.reference_points import plain_segment_cost, reference_point_route
from service.engine.router import Router, RouterConfig
from service.errors import NoRoute, SearchTooLarge
from tests.engine.test_alt import assert_valid_path, labels_of
from tests.engine.test_route import rasters
from tests.ops.test_positions import point_in, worlds

PROPS = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def sides(n: int):
    return bidirectional.BiWorkspace(n)


def route(grid, start, dest, res, cut, bounds=astar.NO_BOUNDS, hscale=None, budget=0, ws=None):
    ends = points.ends_of(grid, start, dest, res, cut)
    hscale = grid.min_slowness if hscale is None else hscale
    ws = ws or sides(grid.codes.size)
    return bidirectional.find_route(grid, ws, ends, res, cut, hscale, bounds, budget)


@PROPS
@given(rasters(max_side=18), st.booleans(), st.integers(0, 8), st.booleans(), st.booleans())
def test_cells_equal_the_reference(case, cut, count, compact, heuristic):
    """Random rasters, walls, diagonal chains, mazes, non-square pixels; 0 to 8 landmarks
    (0: octile only; no heuristic at all: bidirectional Dijkstra)."""
    s, start, dest, res = case
    grid = grid_from_slowness(s)
    marks = build_landmarks(grid, res, labels_of(s), count, 1, compact=compact) if count else None
    bounds = marks.bounds if marks is not None and heuristic else astar.NO_BOUNDS
    hscale = None if heuristic else 0.0
    expected = reference_least_cost(s, start, dest, res, cut)
    ws = sides(grid.codes.size)
    if math.isinf(expected):
        with pytest.raises(NoRoute):
            route(grid, start, dest, res, cut, bounds, hscale, ws=ws)
        return
    found, met = route(grid, start, dest, res, cut, bounds, hscale, ws=ws)
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert_valid_path(found.cells, s, start, dest, res, cut, found.cost)
    # Each chain cell's cost to the destination is that of the path's rest.
    cols = s.shape[1]
    for i in range(met.chain.size):
        rest = np.column_stack((met.chain[i:] // cols, met.chain[i:] % cols))
        assert met.chain_cost[i] == pytest.approx(path_cost(rest, s, res), rel=1e-9, abs=1e-9)
    # Every cell the destination's side settled has its exact cost (a tree to reuse).
    ids, g, flag = ws.saved()
    closed = (flag & astar.CLOSED) != 0
    for v, cost in list(zip(ids[closed], g[closed]))[:20]:
        cell = (int(v // cols), int(v % cols))
        assert cost == pytest.approx(
            reference_least_cost(s, cell, dest, res, cut), rel=1e-9, abs=1e-12
        )


@PROPS
@given(worlds(max_side=12), st.data(), st.booleans(), st.integers(0, 6))
def test_points_equal_the_reference(world, data, cut, count):
    """Exact start and destination points anywhere in passable cells."""
    s, sampling = world
    p, q = point_in(data.draw, s), point_in(data.draw, s)
    grid = grid_from_slowness(s)
    marks = build_landmarks(grid, sampling, labels_of(s), count, 1) if count else None
    bounds = marks.bounds if marks is not None else astar.NO_BOUNDS
    expected = reference_point_route(s, p, q, sampling, cut)
    try:
        found, _ = route(grid, p, q, sampling, cut, bounds)
    except NoRoute:
        assert expected == math.inf
        return
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    line = found.polyline
    assert tuple(line[0]) == p and tuple(line[-1]) == q
    pieces = [plain_segment_cost(a, b, s, sampling, cut) for a, b in zip(line[:-1], line[1:])]
    assert sum(pieces) == pytest.approx(expected, rel=1e-9, abs=1e-12)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(max_side=12), st.data(), st.booleans())
def test_router_trees_from_the_meeting_answer_other_starts(world, data, cut):
    """A router with landmarks searches both ways; the destination's side, cached, answers
    (or is resumed for) later starts exactly."""
    s, sampling = world
    grid = grid_from_slowness(s)
    config = RouterConfig(
        landmarks=3, landmark_min_cells=0, landmark_min_region=1, bidirectional_min_cells=0
    )
    router = Router(grid, sampling, lambda _cc: labels_of(s), config)
    router.preprocess()
    q = point_in(data.draw, s)
    for _ in range(3):
        p = point_in(data.draw, s)
        expected = reference_point_route(s, p, q, sampling, cut)
        try:
            found = router.path(p, q, cut)
        except NoRoute:
            assert expected == math.inf
            continue
        assert found.method in ("alt", "reuse")
        assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_the_budget_stops_both_sides():
    s = np.ones((60, 60))
    grid = grid_from_slowness(s)
    with pytest.raises(SearchTooLarge):
        route(grid, (0, 0), (59, 59), (1.0, 1.0), False, hscale=0.0, budget=50)
    found, met = route(grid, (0, 0), (59, 59), (1.0, 1.0), False, hscale=0.0)
    assert found.cost == pytest.approx(59 * math.sqrt(2)) and met.expanded > 50


def test_a_wall_with_a_gap_is_found_from_both_sides():
    s = np.ones((9, 9))
    s[:, 4] = np.inf
    s[8, 4] = 1.0
    found, _ = route(grid_from_slowness(s), (0, 0), (0, 8), (1.0, 1.0), False)
    assert found.cost == pytest.approx(reference_least_cost(s, (0, 0), (0, 8)), rel=1e-12)
    s[8, 4] = np.inf
    with pytest.raises(NoRoute):
        route(grid_from_slowness(s), (0, 0), (0, 8), (1.0, 1.0), False)
