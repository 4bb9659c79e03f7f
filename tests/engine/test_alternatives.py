"""Alternative routes: two corridors against a reference, and properties on random rasters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.engine.alternatives import alternative_paths
from service.engine.grid import grid_from_slowness
from service.engine.paths import Graph, line_cost
from service.engine.reference import path_cost, reference_least_cost
from service.engine.reference_points import reference_point_route
from service.engine.segments import through_centres
from service.errors import NoRoute

START, DEST = (10, 3), (10, 36)


def ring(seed: int) -> np.ndarray:
    """A ring of passable ground (3 cells wide) round a NO-GO block; lanes of random cost."""
    rng = np.random.default_rng(seed)
    s = np.full((20, 40), np.inf)
    s[2:18, 2:38] = 1.0
    s[5:15, 5:35] = np.inf
    s[2:5, 5:35] = 1.0 + rng.random((3, 30)) * rng.uniform(0.1, 1.0)
    s[15:18, 5:35] = 1.0 + rng.random((3, 30)) * rng.uniform(0.1, 1.0)
    return s


def forced(s: np.ndarray, lane: str) -> float:
    """Reference cost with the other lane closed."""
    closed = s.copy()
    rows = slice(15, 18) if lane == "upper" else slice(2, 5)
    closed[rows, 5:35] = np.inf
    return reference_least_cost(closed, START, DEST)


def shares(a, b, width) -> float:
    """Plain loop: share of a's length whose steps have both cells near b (Chebyshev)."""
    near = [any(max(abs(r - q), abs(c - p)) <= width for q, p in b) for r, c in a]
    total = shared = 0.0
    for i in range(len(a) - 1):
        step = math.hypot(a[i + 1][0] - a[i][0], a[i + 1][1] - a[i][1])
        total += step
        shared += step if near[i] and near[i + 1] else 0.0
    return shared / total


@pytest.mark.parametrize("seed", range(6))
def test_two_corridors_are_found_with_exact_costs(seed):
    s = ring(seed)
    found = alternative_paths(
        grid_from_slowness(s), START, DEST, (1.0, 1.0), Graph(), 2, max_stretch=3.0
    )
    want = sorted([forced(s, "upper"), forced(s, "lower")])
    assert [r.cost for r in found.routes] == pytest.approx(want, rel=1e-9)
    assert found.note is None
    for r in found.routes:
        assert path_cost(r.cells.tolist(), s) == pytest.approx(r.cost, rel=1e-12)
    a, b = (r.cells.tolist() for r in found.routes)
    assert max(shares(a, b, 3), shares(b, a, 3)) <= 0.5
    assert found.routes[1].shared_share == pytest.approx(max(shares(a, b, 3), shares(b, a, 3)))


def test_a_tight_stretch_says_why_fewer_came_back():
    s = ring(0)
    s[15:18, 5:35] = 3.0  # the lower lane is far dearer than 1.1x the upper one
    found = alternative_paths(
        grid_from_slowness(s), START, DEST, (1.0, 1.0), Graph(), 3, max_stretch=1.1
    )
    assert len(found.routes) == 1
    assert found.note.startswith("only 1 of 3 routes within 1.1x the optimum differ enough")
    assert found.routes[0].cost == pytest.approx(reference_least_cost(s, START, DEST))


def test_one_cell_route_is_the_only_route():
    found = alternative_paths(
        grid_from_slowness(np.ones((3, 3))), (1, 1), (1, 1), (1.0, 1.0), Graph(), 3
    )
    assert [r.cost for r in found.routes] == [0.0]
    assert "share a cell" in found.note


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        alternative_paths(
            grid_from_slowness(np.ones((3, 3))), (0, 0), (2, 2), (1.0, 1.0), Graph(), 0
        )


@st.composite
def rasters(draw):
    rows, cols = draw(st.integers(4, 12)), draw(st.integers(4, 12))
    cells = draw(
        st.lists(
            st.sampled_from([1.0, 1.2, 1.5, 2.0, 4.0, math.inf]),
            min_size=rows * cols,
            max_size=rows * cols,
        )
    )
    s = np.array(cells).reshape(rows, cols)
    s[0, 0] = s[-1, -1] = 1.0
    return s


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    s=rasters(),
    k=st.integers(1, 4),
    stretch=st.sampled_from([1.0, 1.3, 2.0]),
    shared=st.sampled_from([0.2, 0.5, 0.9]),
    width=st.integers(0, 2),
    cut=st.booleans(),
)
def test_routes_are_sorted_within_stretch_and_different(s, k, stretch, shared, width, cut):
    start, dest = (0, 0), (s.shape[0] - 1, s.shape[1] - 1)
    best = reference_least_cost(s, start, dest, corner_cutting=cut)
    if math.isinf(best):
        return
    found = alternative_paths(
        grid_from_slowness(s),
        start,
        dest,
        (1.0, 1.0),
        Graph(cut),
        k,
        max_stretch=stretch,
        max_shared=shared,
        corridor_cells=width,
    )
    costs = [r.cost for r in found.routes]
    assert 1 <= len(costs) <= k
    assert (found.note is None) == (len(costs) == k)
    assert costs == sorted(costs)
    assert costs[0] == pytest.approx(best, rel=1e-9)
    for i, r in enumerate(found.routes):
        path = r.cells.tolist()
        assert path[0] == list(start) and path[-1] == list(dest)
        assert all(max(abs(a - c), abs(b - d)) == 1 for (a, b), (c, d) in zip(path, path[1:]))
        assert best * (1 - 1e-9) <= path_cost(path, s) <= stretch * best * (1 + 1e-9)
        assert path_cost(path, s) == pytest.approx(r.cost, rel=1e-12)
        for other in found.routes[:i]:
            o = other.cells.tolist()
            assert max(shares(path, o, width), shares(o, path, width)) <= shared + 1e-12


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    s=rasters(),
    data=st.data(),
    cut=st.booleans(),
    neighbours=st.sampled_from([8, 16]),
    slope=st.booleans(),
)
def test_alternatives_from_points_run_from_the_points(s, data, cut, neighbours, slope):
    """From exact points every route is a polyline from the start point to the
    destination point costing what its polyline does, never dearer than the same cells
    joined through their centres (a path the polish could have taken), the optimum
    first."""
    rows, cols = s.shape
    p = (data.draw(st.floats(-0.49, 0.49)), data.draw(st.floats(-0.49, 0.49)))
    q = (rows - 1 + data.draw(st.floats(-0.49, 0.49)), cols - 1 + data.draw(st.floats(-0.49, 0.49)))
    heights = None
    if slope:
        heights = np.random.default_rng(rows * cols).random(s.shape) * 3.0
    graph = Graph(cut, neighbours, heights)
    grid = grid_from_slowness(s)
    try:
        found = alternative_paths(
            grid,
            (0, 0),
            (rows - 1, cols - 1),
            (1.0, 1.0),
            graph,
            3,
            max_stretch=2.0,
            max_shared=0.9,
            ends=(p, q),
        )
    except NoRoute:
        return
    if not slope:  # the optimum from the points, to the reference
        best = reference_point_route(s, p, q, (1.0, 1.0), cut, neighbours)
        assert found.routes[0].cost == pytest.approx(best, rel=1e-9)
    for route in found.routes:
        line = route.points
        assert tuple(line[0]) == p and tuple(line[-1]) == q
        assert line_cost(line, grid.codes, grid.lut, (1.0, 1.0), graph) == pytest.approx(
            route.cost, rel=1e-9
        )
        via = through_centres(p, route.cells, q)
        assert route.cost <= line_cost(via, grid.codes, grid.lut, (1.0, 1.0), graph) * (1 + 1e-9)
    costs = [r.cost for r in found.routes]
    assert costs == sorted(costs)
