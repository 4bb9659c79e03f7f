"""Continuous positions: routes and walks from exact points, against the plain references.

Random rasters with NO-GO cells, NO-GO walls drawn as diagonal chains, non-square
pixels; points anywhere in passable cells (centre coordinates: the centre of cell
``(r, c)`` is ``(r, c)``).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from service.engine.grid import grid_from_slowness
from service.engine.reference_points import (
    cell_at,
    plain_segment_cost,
    plain_segment_ends,
    reference_point_route,
    reference_walk,
)
from service.engine.route import find_path
from service.engine.router import Router, RouterConfig
from service.engine.segments import joins_directly, polyline_length, segment_cost
from service.engine.walk import polyline_walk
from service.errors import NoRoute

EIGHT = np.ones((3, 3), dtype=bool)
EIGHT_MOVES = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
SAMPLINGS = [(1.0, 1.0), (10.0, 20.0), (2.5, 1.0)]
PROPS = settings(
    max_examples=int(os.environ.get("PROPS_EXAMPLES", "150")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


@st.composite
def worlds(draw, max_side=9):
    """``(slowness, sampling)``: random costs, NO-GO specks, maybe a diagonal wall."""
    rows = draw(st.integers(2, max_side))
    cols = draw(st.integers(2, max_side))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    s = 1.0 + rng.random((rows, cols)) * draw(st.sampled_from([0.0, 1.0, 4.0]))
    s[rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.1, 0.25]))] = np.inf
    if draw(st.booleans()):  # a NO-GO wall as a diagonal chain, with a gap maybe
        k = draw(st.integers(-rows, cols))
        for r in range(rows):
            if 0 <= r + k < cols and rng.random() > 0.1:
                s[r, r + k] = np.inf
    return s, draw(st.sampled_from(SAMPLINGS))


def point_in(draw, s, passable=True):
    rows, cols = s.shape
    r = draw(st.floats(-0.5, rows - 0.5 - 1e-9, allow_nan=False))
    c = draw(st.floats(-0.5, cols - 0.5 - 1e-9, allow_nan=False))
    r = draw(
        st.sampled_from([r, float(round(r)), round(r) + 0.5 if round(r) + 0.5 < rows - 0.5 else r])
    )
    p = (r, c)
    if passable:
        assume(math.isfinite(s[cell_at(p[0], p[1], s.shape)]))
    return p


def labels(s):
    return lambda _cc: ndimage.label(np.isfinite(s), structure=EIGHT)[0].astype(np.int32)


def router_of(s, sampling, landmarks=0, bidirectional_min_cells=2000):
    config = RouterConfig(
        landmarks=landmarks,
        landmark_min_cells=0,
        landmark_min_region=1,
        bidirectional_min_cells=bidirectional_min_cells,
    )
    router = Router(grid_from_slowness(s), sampling, labels(s), config)
    if landmarks:
        router.preprocess()
    return router


@PROPS
@given(worlds(), st.data(), st.booleans())
def test_segment_costs_equal_the_plain_crossing(world, data, cut):
    s, sampling = world
    grid = grid_from_slowness(s)
    p, q = point_in(data.draw, s, False), point_in(data.draw, s, False)
    fast = segment_cost(p[0], p[1], q[0], q[1], grid.codes, grid.lut, *sampling, cut)
    plain = plain_segment_cost(p, q, s, sampling, cut)
    assert fast == pytest.approx(plain, rel=1e-9, abs=1e-12) or fast == plain == math.inf
    if math.isfinite(plain):  # a point on the segment splits its cost exactly
        t = data.draw(st.floats(0.0, 1.0))
        # a part shorter than the crossing tolerance is one piece in its midpoint's cell,
        # which rounding may put across an edge the segment only touches
        length = math.hypot(q[0] - p[0], q[1] - p[1])
        assume(t == 0.0 or t == 1.0 or min(t, 1.0 - t) * length > 1e-6)
        m = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
        parts = plain_segment_cost(p, m, s, sampling, cut) + plain_segment_cost(
            m, q, s, sampling, cut
        )
        assert parts == pytest.approx(plain, rel=1e-9, abs=1e-9)


@PROPS
@given(
    worlds(),
    st.data(),
    st.booleans(),
    st.sampled_from(["astar", "dijkstra", "alt", "bidirectional", "reuse"]),
)
def test_route_costs_equal_the_reference(world, data, cut, how):
    """(6): every engine of the 8-neighbour planar graph, to 1e-9 of the reference."""
    s, sampling = world
    p, q = point_in(data.draw, s), point_in(data.draw, s)
    expected = reference_point_route(s, p, q, sampling, cut)
    grid = grid_from_slowness(s)
    try:
        if how == "dijkstra":
            found = find_path(grid, p, q, sampling, cut, heuristic=False)
        elif how == "astar":
            found = find_path(grid, p, q, sampling, cut)
        else:
            tables = how in ("alt", "bidirectional")
            both_ways = 0 if how == "bidirectional" else 2000
            router = router_of(s, sampling, 4 if tables else 0, both_ways)
            assert (router.landmarks is not None) == tables
            if how == "reuse":  # a tree toward q from another start, then read or resumed
                other = point_in(data.draw, s)
                try:
                    router.path(other, q, cut)
                except NoRoute:
                    pass
            found = router.path(p, q, cut)
    except NoRoute:
        assert expected == math.inf
        return
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    line = found.polyline
    assert tuple(line[0]) == p and tuple(line[-1]) == q
    pieces = [plain_segment_cost(a, b, s, sampling, cut) for a, b in zip(line[:-1], line[1:])]
    assert sum(pieces) == pytest.approx(expected, rel=1e-9, abs=1e-12)


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from([0.7, 2.0]))
def test_walks_equal_the_reference_and_measure_the_polyline(world, data, cut, vmax):
    """(2) and (4): ``distance_m`` is the polyline length to ``position``, which lies in a
    passable cell, also when NO-GO stopped the unit (straight walks)."""
    s, sampling = world
    grid = grid_from_slowness(s)
    p, q = point_in(data.draw, s), point_in(data.draw, s, False)
    step = data.draw(st.floats(0.0, 200.0))
    line = np.array([p, q])
    got = polyline_walk(line, grid, sampling, vmax, step, cut)
    distance, used, pos, blocked, reached = reference_walk(
        line.tolist(), s, sampling, vmax, step, cut
    )
    assert got.distance_m == pytest.approx(distance, rel=1e-9, abs=1e-9)
    assert got.time_s == pytest.approx(used, rel=1e-9, abs=1e-9)
    assert got.position == pytest.approx(pos, rel=1e-9, abs=1e-9)
    assert (got.blocked, got.reached_destination) == (blocked, reached)
    assert polyline_length([p, got.position], sampling) == pytest.approx(got.distance_m, abs=1e-9)
    here = cell_at(*got.position, s.shape)
    assert math.isfinite(s[here])
    if got.blocked:  # a route can be planned from where it stands, back to its start
        router = router_of(s, sampling)
        assert router.path(got.position, p, cut).cost < math.inf


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from([0.7, 2.0]))
def test_stepping_is_additive_and_a_loop_arrives_on_time(world, data, cut, vmax):
    """(1) T then T equals 2T when the route from the middle is the same; (3) a loop
    feeding ``position`` back arrives in 0.99 to 1.001 of the route's time, and the
    summed distances are the distance travelled."""
    s, sampling = world
    grid = grid_from_slowness(s)
    p, q = point_in(data.draw, s), point_in(data.draw, s)
    router = router_of(s, sampling)
    try:
        route = router.path(p, q, cut)
    except NoRoute:
        return
    total = route.cost / vmax
    step = data.draw(st.floats(0.05, 1.0)) * max(total, 1e-3)
    once = polyline_walk(route.polyline, grid, sampling, vmax, 2 * step, cut)
    first = polyline_walk(route.polyline, grid, sampling, vmax, step, cut)
    again = router.path(first.position, q, cut)
    second = polyline_walk(again.polyline, grid, sampling, vmax, step, cut)
    # (a point within ON_SEGMENT cells of a segment is on it: costs move by ~1e-8)
    rest = route.cost - first.time_s * vmax
    assert again.cost <= rest + 1e-7 * max(route.cost, 1)
    on = plain_segment_ends(first.position, EIGHT_MOVES, s.shape)
    if first.cells_passed and on and not joins_directly(first.position, q, s.shape):
        # past its first entry and on a move's segment: it joins the graph there and the
        # route goes on at the same remaining cost (no corner to cut; only a destination
        # in a neighbouring cell is also joined straight)
        assert again.cost == pytest.approx(rest, rel=1e-6, abs=1e-7)
    if again.cost == pytest.approx(rest, rel=1e-9, abs=1e-9):
        assert first.distance_m + second.distance_m == pytest.approx(
            once.distance_m, rel=1e-6, abs=1e-9
        )
        tail = route.polyline[first.cells_passed + 1 :]  # after the segment it stands on
        if again.polyline[1:].shape != tail.shape or not np.allclose(again.polyline[1:], tail):
            return  # another route of the same cost
        assert second.position == pytest.approx(once.position, rel=1e-6, abs=1e-6)
    # the loop
    here, clock, walked = p, 0.0, 0.0
    for _ in range(10_000):
        leg = router.path(here, q, cut)
        out = polyline_walk(leg.polyline, grid, sampling, vmax, step, cut)
        walked += out.distance_m
        clock += out.time_s
        assert polyline_length([here, out.position], sampling) <= out.distance_m + 1e-9
        here = out.position
        if out.reached_destination:
            break
    assert out.reached_destination
    # Re-planning never finds a dearer way; on these tiny rasters one corner cut may
    # save more than 1 % (the 0.99 bound is checked on a larger raster below).
    assert clock <= total * (1 + 1e-7) + 1e-7
    straight = math.hypot((q[0] - p[0]) * sampling[0], (q[1] - p[1]) * sampling[1])
    assert clock >= straight * float(s[np.isfinite(s)].min()) / vmax - 1e-9


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_simulator_loop_arrives_on_time_on_a_larger_raster(seed):
    """(3) on 80 x 80 cells of random cost with NO-GO specks, ten units each."""
    rng = np.random.default_rng(seed)
    s = 1.0 + rng.random((80, 80)) * 4
    s[rng.random(s.shape) < 0.08] = np.inf
    sampling = (10.0, 12.5)
    grid = grid_from_slowness(s)
    router = router_of(s, sampling)
    free = np.argwhere(np.isfinite(s))
    ratios = []
    for _ in range(10):
        a, b = free[rng.integers(len(free), size=2)]
        p = (a[0] + rng.uniform(-0.5, 0.5), a[1] + rng.uniform(-0.5, 0.5))
        q = (b[0] + rng.uniform(-0.5, 0.5), b[1] + rng.uniform(-0.5, 0.5))
        try:
            route = router.path(p, q, False)
        except NoRoute:
            continue
        vmax, step = 1.5, 60.0
        here, clock, walked, moved = p, 0.0, 0.0, 0.0
        while True:
            out = polyline_walk(router.path(here, q, False).polyline, grid, sampling, vmax, step)
            walked += out.distance_m
            moved += polyline_length([here, out.position], sampling)
            clock += out.time_s
            here = out.position
            if out.reached_destination:
                break
        ratios.append(clock / (route.cost / vmax))
        assert moved <= walked + 1e-9  # a step may turn corners, never cut through them
    # Never dearer. From a point on a segment a re-plan continues the same route; only
    # the first piece (start to entry, off the graph) and a destination in a neighbouring
    # cell (joined straight) can cut a corner: most units arrive exactly on time.
    assert max(ratios) <= 1 + 1e-9 and min(ratios) >= 0.99
    assert sum(r == pytest.approx(1.0, rel=1e-9) for r in ratios) >= len(ratios) // 2
    assert np.median(ratios) >= 0.99


def _open_joins(s, x, q, sampling, cut):
    """The centres point ``x`` joins by an unblocked segment, and whether it joins ``q``."""
    rows, cols = s.shape
    cr, cc = cell_at(x[0], x[1], s.shape)
    near = [(r, c) for r in (cr - 1, cr, cr + 1) for c in (cc - 1, cc, cc + 1)]
    near = [(r, c) for r, c in near if 0 <= r < rows and 0 <= c < cols]
    open_ = frozenset(e for e in near if plain_segment_cost(x, e, s, sampling, cut) < math.inf)
    direct = cell_at(q[0], q[1], s.shape) in near
    return open_, direct and plain_segment_cost(x, q, s, sampling, cut) < math.inf


@PROPS
@given(worlds(), st.data(), st.booleans())
def test_moving_the_start_changes_the_cost_smoothly(world, data, cut):
    """(5): a start moved by d inside its cell changes the cost by at most (d + a quarter
    cell) times the largest slowness, for starts off the move segments whose joins are
    open alike (the same centres, and the destination, reached by an unblocked segment).
    Where the joins change the cost may jump: across a cell edge the centres a point
    joins change (hypothesis found 0.632 and 0.841 cells of change for 0.25-cell moves on
    uniform ground); onto a segment a point joins only its ends (so a re-plan continues
    the route it is on), which costs up to a corner cut (0.60 cells found) more than a
    point beside it; and a join a NO-GO corner blocks for one start but not for the
    other (6 of 3 326 random moves inside a cell beyond the bound, 0.755 cells at worst;
    with the joins open alike none of 16 060)."""
    s, sampling = world
    p, q = point_in(data.draw, s), point_in(data.draw, s)
    dr = data.draw(st.floats(-0.3, 0.3))
    dc = data.draw(st.floats(-0.3, 0.3))
    p2 = (p[0] + dr, p[1] + dc)
    rows, cols = s.shape
    assume(-0.5 <= p2[0] < rows - 0.5 and -0.5 <= p2[1] < cols - 0.5)
    assume(math.isfinite(s[cell_at(*p2, s.shape)]))
    assume(cell_at(*p2, s.shape) == cell_at(*p, s.shape))  # the same cell: the same joins
    assume(not any(plain_segment_ends(x, EIGHT_MOVES, s.shape) for x in (p, p2)))
    assume(_open_joins(s, p, q, sampling, cut) == _open_joins(s, p2, q, sampling, cut))
    a = reference_point_route(s, p, q, sampling, cut)
    b = reference_point_route(s, p2, q, sampling, cut)
    assume(math.isfinite(a) and math.isfinite(b))
    # the start can only move within its passable surroundings: the straight move is free
    assume(plain_segment_cost(p, p2, s, sampling, cut) < math.inf)
    d = math.hypot(dr * sampling[0], dc * sampling[1])
    quarter = max(sampling) / 4
    top = float(s[np.isfinite(s)].max())
    assert abs(a - b) <= (d + quarter) * top + 1e-9


@PROPS
@given(worlds(max_side=7), st.data(), st.booleans())
def test_cost_distance_from_a_point_equals_the_reference(world, data, cut):
    """Reach from a point: every cell's cost is the route cost from the point to its
    centre."""
    from service.engine.costdistance import cost_distance, join_near_centres, point_sources

    s, sampling = world
    grid = grid_from_slowness(s)
    p = point_in(data.draw, s)
    seeds, start = point_sources([p], grid, sampling, cut)
    cost, back = cost_distance(grid, seeds, sampling, cut, source_costs=start)
    join_near_centres([p], grid, sampling, cut, cost, back, np.inf)
    for r, c in np.ndindex(s.shape):
        want = reference_point_route(s, p, (float(r), float(c)), sampling, cut)
        assert cost[r, c] == pytest.approx(want, rel=1e-9, abs=1e-12) or cost[r, c] == want


@PROPS
@given(worlds(), st.data(), st.booleans())
def test_16_neighbour_route_costs_equal_the_reference(world, data, cut):
    """(6) with knight's moves: from exact points, to 1e-9 of the reference."""
    from service.engine.knight import find_path16_points

    s, sampling = world
    p, q = point_in(data.draw, s), point_in(data.draw, s)
    expected = reference_point_route(s, p, q, sampling, cut, neighbours=16)
    try:
        found = find_path16_points(grid_from_slowness(s), p, q, sampling, cut)
    except NoRoute:
        assert expected == math.inf
        return
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    line = found.polyline
    assert tuple(line[0]) == p and tuple(line[-1]) == q
    pieces = [plain_segment_cost(a, b, s, sampling, cut) for a, b in zip(line[:-1], line[1:])]
    assert sum(pieces) == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_a_point_on_a_corner_belongs_to_its_floor_cell_in_the_reference_too():
    """A destination exactly on the corner of a cell sealed off by a diagonal wall: it
    belongs to that cell (floor rule), so there is no route, though a segment from the
    start's side could touch the corner; the reference says so too."""
    s = np.ones((3, 6))
    s[0, 4] = s[1, 3] = s[2, 2] = np.inf
    p, q = (-0.4, -0.4), (1.5, 2.5)  # the corner shared by cells (1, 2) and (2, 3)
    assert cell_at(*q, s.shape) == (2, 3)
    assert reference_point_route(s, p, q, (10.0, 10.0), False) == math.inf
    with pytest.raises(NoRoute):
        router_of(s, (10.0, 10.0)).path(p, q, False)
    # with corner cutting the corner is passable, and both agree on the cost
    want = reference_point_route(s, p, q, (10.0, 10.0), True)
    got = router_of(s, (10.0, 10.0)).path(p, q, True).cost
    assert got == pytest.approx(want, rel=1e-9)


def corner_or_point(draw, s):
    """A point in ``s``, often exactly on a grid corner (round map coordinates are)."""
    rows, cols = s.shape
    if draw(st.booleans()):
        return (draw(st.integers(0, rows - 2)) + 0.5, draw(st.integers(0, cols - 2)) + 0.5)
    return point_in(draw, s, False)


@PROPS
@given(worlds(), st.data(), st.booleans())
def test_a_straight_walk_arrives_exactly_when_its_segment_has_a_cost(world, data, cut):
    """With time enough, a straight walk reaches its end if and only if the segment is
    not blocked, also from or to a grid corner (leaving or entering the corner's own cell
    diagonally, between two NO-GO cells, is squeezed as a diagonal move is)."""
    s, sampling = world
    grid = grid_from_slowness(s)
    p, q = corner_or_point(data.draw, s), corner_or_point(data.draw, s)
    # (an end whose own cell is NO-GO, on its edge, is stopped short of by design)
    assume(math.isfinite(s[cell_at(p[0], p[1], s.shape)]))
    assume(math.isfinite(s[cell_at(q[0], q[1], s.shape)]))
    got = polyline_walk(np.array([p, q]), grid, sampling, 1.0, 1e6, cut)
    cost = plain_segment_cost(p, q, s, sampling, cut)
    assert got.reached_destination == math.isfinite(cost)
    expected = reference_walk([p, q], s, sampling, 1.0, 1e6, cut)
    assert (got.blocked, got.reached_destination) == (expected[3], expected[4])
    assert got.position == pytest.approx(expected[2], rel=1e-9, abs=1e-9)


def test_a_walk_into_a_squeezed_corner_stops_short_of_it():
    s = np.ones((3, 3))
    s[0, 1] = s[1, 0] = np.inf  # the corner (0.5, 0.5) is squeezed between them
    grid = grid_from_slowness(s)
    into = polyline_walk(np.array([(0.0, 0.0), (0.5, 0.5)]), grid, (1.0, 1.0), 1.0, 10.0)
    assert into.blocked and into.blocked_reason == "diagonal_squeeze"
    assert into.position[0] < 0.5 and cell_at(*into.position, s.shape) == (0, 0)
    cut = polyline_walk(np.array([(0.0, 0.0), (0.5, 0.5)]), grid, (1.0, 1.0), 1.0, 10.0, True)
    assert cut.reached_destination
    # from the corner's own cell side it is no squeeze
    assert polyline_walk(
        np.array([(2.0, 2.0), (0.5, 0.5)]), grid, (1.0, 1.0), 1.0, 10.0
    ).reached_destination
