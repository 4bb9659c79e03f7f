"""Slope-true routes and walks from exact points, against the plain references.

Random rasters with NO-GO specks and diagonal NO-GO walls, non-square pixels, random
heights (some NaN, some steep), 8 and 16 neighbours, both corner modes; points anywhere,
snapped at random onto cell edges, grid corners, centres and move segments.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from service.engine.grid import grid_from_slowness
from service.engine.knight import find_path16
from service.engine.reference_points import cell_at
from service.engine.reference_slope import (
    plain_piece,
    reference_slope_length,
    reference_slope_route,
)
from service.engine.slope import find_path_3d
from service.engine.slope_points import (
    find_path_slope_points,
    moves_of,
    slope_polyline_cost,
    slope_polyline_length,
)
from service.engine.slope_walk import slope_polyline_walk
from service.engine.surface import mean_sqrt, piece_cost, piece_length
from service.errors import NoRoute

SAMPLINGS = [(1.0, 1.0), (10.0, 20.0), (2.5, 1.0)]
PROPS = settings(
    max_examples=int(os.environ.get("PROPS_EXAMPLES", "60")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@st.composite
def worlds(draw, max_side=7):
    """``(slowness, heights, sampling)``."""
    rows, cols = draw(st.integers(1, max_side)), draw(st.integers(2, max_side))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    s = 1.0 + rng.random((rows, cols)) * draw(st.sampled_from([0.0, 1.0, 4.0]))
    s[rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.1, 0.25]))] = np.inf
    if draw(st.booleans()):  # a NO-GO wall as a diagonal chain, with a gap maybe
        k = draw(st.integers(-rows, cols))
        for r in range(rows):
            if 0 <= r + k < cols and rng.random() > 0.1:
                s[r, r + k] = np.inf
    sampling = draw(st.sampled_from(SAMPLINGS))
    steep = draw(st.sampled_from([0.0, 0.3, 3.0]))  # height change per metre, roughly
    z = (rng.normal(0.0, 1.0, (rows, cols)) * steep * max(sampling)).astype(np.float32)
    z[rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.1]))] = np.nan
    return s, z, sampling


def point_in(draw, shape, s=None):
    """A point: anywhere, or on an edge, a corner, a centre, or a move's segment."""
    rows, cols = shape
    r = draw(st.floats(-0.5, rows - 0.5 - 1e-9, allow_nan=False))
    c = draw(st.floats(-0.5, cols - 0.5 - 1e-9, allow_nan=False))
    how = draw(st.sampled_from(["any", "edge", "corner", "centre", "segment"]))
    if how == "edge":
        r = min(math.floor(r) + 0.5, rows - 0.5 - 1e-9)
    elif how == "corner":
        r, c = (min(math.floor(x) + 0.5, n - 0.5 - 1e-9) for x, n in ((r, rows), (c, cols)))
    elif how == "centre":
        r, c = float(round(r)), float(round(c))
    elif how == "segment":
        a = (draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1)))
        dr, dc = draw(st.sampled_from([(0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, -1)]))
        t = draw(st.floats(0.01, 0.99))
        r, c = a[0] + t * dr, a[1] + t * dc
        assume(-0.5 <= r < rows - 0.5 and -0.5 <= c < cols - 0.5)
    p = (float(r), float(c))
    if s is not None:
        assume(math.isfinite(s[cell_at(p[0], p[1], s.shape)]))
    return p


def rel(*points) -> float:
    """The relative tolerance against the reference: 1e-9, or 1e-7 when a point lies a
    hair off a line of centres (1e-9 to 1e-5 cells): a piece from it nearly along the
    line crosses the 1e-8 band where the ground turns straight at so small an angle that
    the band's edge, and so the cost, is only known to ~1e-16 / angle (rounding)."""
    moves = [(0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1)]
    for r, c in points:
        for mr, mc in moves:
            e = mc * r - mr * c
            off = abs(e - math.floor(e + 0.5)) / math.hypot(mr, mc)
            if 1e-9 < off < 1e-5:
                return 1e-7
    return 1e-9


def test_mean_sqrt_is_stable_where_the_closed_form_cancels():
    for w0, w1 in [(3.0, 3.0 + 1e-11), (-2.0, -2.0 - 1e-9), (1e-12, 3e-12), (-1e-9, 1e-9)]:
        mid = (w0 + w1) / 2
        assert mean_sqrt(w0, w1) == pytest.approx(math.sqrt(1 + mid * mid), rel=1e-13)
    # (F(4) - F(-3)) / 7 with F(w) = (w sqrt(1 + w^2) + asinh w) / 2
    f = lambda w: (w * math.sqrt(1 + w * w) + math.asinh(w)) / 2  # noqa: E731
    assert mean_sqrt(-3.0, 4.0) == pytest.approx((f(4.0) - f(-3.0)) / 7, rel=1e-14)


def test_worked_example_of_the_docs():
    z = np.array([[0.0, 0.0], [0.0, 4.0]], dtype=np.float32)
    dr, dc = moves_of(8)
    assert piece_length(0.0, 0.0, 1.0, 1.0, z, 1.0, 1.0, dr, dc) == pytest.approx(math.sqrt(18))
    assert piece_length(0.5, 0.5, 1.0, 1.0, z, 1.0, 1.0, dr, dc) == pytest.approx(math.sqrt(18) / 2)
    assert piece_length(0.5, 0.0, 0.5, 1.0, z, 1.0, 1.0, dr, dc) == pytest.approx(math.sqrt(5))


@PROPS
@given(worlds(), st.data(), st.sampled_from([8, 16]))
def test_piece_costs_equal_the_quadrature(world, data, neighbours):
    s, z, sampling = world
    grid = grid_from_slowness(s)
    p, q = point_in(data.draw, s.shape), point_in(data.draw, s.shape)
    dr, dc = moves_of(neighbours)
    args = (p[0], p[1], q[0], q[1])
    length = piece_length(*args, z, *sampling, dr, dc)
    want = reference_slope_length([p, q], z, sampling, neighbours)
    assert length == pytest.approx(want, rel=rel(p, q), abs=1e-12)
    cost = piece_cost(*args, grid.codes, grid.lut, z, *sampling, dr, dc)
    want = plain_piece(p, q, s, z, sampling, neighbours)
    assert cost == pytest.approx(want, rel=rel(p, q), abs=1e-12)
    # additive at any point on the piece
    t = data.draw(st.floats(0.0, 1.0))
    x = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
    split = piece_length(p[0], p[1], *x, z, *sampling, dr, dc) + piece_length(
        *x, q[0], q[1], z, *sampling, dr, dc
    )
    assert split == pytest.approx(length, rel=1e-9, abs=1e-9)


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from([8, 16]))
def test_route_costs_equal_the_reference(world, data, cut, neighbours):
    s, z, sampling = world
    grid = grid_from_slowness(s)
    p, q = point_in(data.draw, s.shape, s), point_in(data.draw, s.shape, s)
    expected = reference_slope_route(s, z, p, q, sampling, cut, neighbours)
    if not math.isfinite(expected):
        with pytest.raises(NoRoute):
            find_path_slope_points(grid, z, p, q, sampling, cut, neighbours)
        return
    found = find_path_slope_points(grid, z, p, q, sampling, cut, neighbours)
    assert found.cost == pytest.approx(expected, rel=rel(p, q), abs=1e-12)
    again = slope_polyline_cost(found.points, grid.codes, grid.lut, z, sampling, cut, neighbours)
    assert again == pytest.approx(expected, rel=rel(p, q), abs=1e-12)
    assert tuple(found.points[0]) == p and tuple(found.points[-1]) == q


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from([8, 16]))
def test_centre_to_centre_costs_are_unchanged(world, data, cut, neighbours):
    s, z, sampling = world
    grid = grid_from_slowness(s)
    rows, cols = s.shape
    a = (data.draw(st.integers(0, rows - 1)), data.draw(st.integers(0, cols - 1)))
    b = (data.draw(st.integers(0, rows - 1)), data.draw(st.integers(0, cols - 1)))
    try:
        if neighbours == 8:
            old = find_path_3d(grid, z, a, b, sampling, cut).cost
        else:
            old = find_path16(grid, a, b, sampling, cut, z).cost
    except NoRoute:
        old = math.inf
    try:
        new = find_path_slope_points(grid, z, a, b, sampling, cut, neighbours).cost
    except NoRoute:
        new = math.inf
    assert new == pytest.approx(old, rel=1e-12)


def _prefix(points, step):
    """The route's polyline from its start to where the walk stands."""
    done = step.cells_passed
    head = [tuple(x) for x in points[: done + 1]]
    return [*head, step.position]


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from([8, 16]), st.sampled_from([0.7, 2.0]))
def test_stepping_is_additive_and_measures_the_ground(world, data, cut, neighbours, vmax):
    """T then T from the returned position equals 2T when the route from there is the
    same; ``distance_m`` is the 3-D length of the polyline walked; the whole route takes
    its cost over ``vmax``."""
    s, z, sampling = world
    grid = grid_from_slowness(s)
    p, q = point_in(data.draw, s.shape, s), point_in(data.draw, s.shape, s)
    try:
        route = find_path_slope_points(grid, z, p, q, sampling, cut, neighbours)
    except NoRoute:
        return
    line = route.points
    walk = lambda pts, t: slope_polyline_walk(  # noqa: E731
        pts, grid, z, sampling, vmax, t, cut, neighbours
    )
    whole = walk(line, math.inf)
    assert whole.reached_destination
    assert whole.time_s == pytest.approx(route.cost / vmax, rel=1e-9, abs=1e-12)
    want = reference_slope_length(line.tolist(), z, sampling, neighbours)
    assert whole.distance_m == pytest.approx(want, rel=rel(p, q), abs=1e-12)
    total = route.cost / vmax
    step = data.draw(st.floats(0.05, 1.0)) * max(total, 1e-3)
    once, first = walk(line, 2 * step), walk(line, step)
    for w in (once, first):  # distance_m is the ground length of the polyline walked
        walked = slope_polyline_length(np.array(_prefix(line, w)), z, sampling, neighbours)
        assert w.distance_m == pytest.approx(walked, rel=1e-9, abs=1e-9)
        assert math.isfinite(s[cell_at(*w.position, s.shape)])
    again = find_path_slope_points(grid, z, first.position, q, sampling, cut, neighbours)
    rest = route.cost - first.time_s * vmax
    if neighbours == 8:
        # (with 16 neighbours a point part-way along a join into a knight's neighbour, or
        # along the direct join, may lie in a cell two columns or rows from the end's cell,
        # which it does not join: then the re-plan can be dearer, as on the planar graph)
        assert again.cost <= rest + 1e-7 * max(route.cost, 1)
    second = walk(again.points, step)
    if again.cost == pytest.approx(rest, rel=1e-9, abs=1e-9):
        tail = line[first.cells_passed + 1 :]
        if again.points[1:].shape != tail.shape or not np.allclose(again.points[1:], tail):
            return  # another route of the same cost
        assert first.distance_m + second.distance_m == pytest.approx(
            once.distance_m, rel=1e-6, abs=1e-9
        )
        assert second.position == pytest.approx(once.position, rel=1e-6, abs=1e-6)
        if abs(2 * step - total) > 1e-9 * total:  # (not arriving on the last bit)
            assert second.reached_destination == once.reached_destination


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from([8, 16]))
def test_straight_walks_over_the_ground(world, data, cut, neighbours):
    """A straight path (one piece over the ground): ``distance_m`` is the quadrature length
    to ``position``, which lies in a passable cell (also when NO-GO stopped the unit);
    T then T equals 2T (the rest of a straight line is the same line)."""
    s, z, sampling = world
    grid = grid_from_slowness(s)
    p, q = point_in(data.draw, s.shape, s), point_in(data.draw, s.shape)
    line = np.array([p, q])
    step = data.draw(st.floats(0.0, 60.0))
    walk = lambda pts, t: slope_polyline_walk(  # noqa: E731
        pts, grid, z, sampling, 1.3, t, cut, neighbours
    )
    once, first = walk(line, 2 * step), walk(line, step)
    for w in (once, first):
        want = reference_slope_length([p, w.position], z, sampling, neighbours)
        assert w.distance_m == pytest.approx(want, rel=rel(p, q), abs=1e-9)
        assert math.isfinite(s[cell_at(*w.position, s.shape)])
    if first.blocked or first.reached_destination:
        return
    second = walk(np.array([first.position, q]), step)
    assert first.distance_m + second.distance_m == pytest.approx(
        once.distance_m, rel=1e-6, abs=1e-9
    )
    assert second.position == pytest.approx(once.position, rel=1e-6, abs=1e-6)


def test_a_slope_walk_into_a_squeezed_corner_stops_short_of_it():
    """As the planar walk: a straight walk over the ground to a grid corner it enters
    diagonally between two NO-GO cells stops 1 mm short (with corner cutting it arrives)."""
    s = np.ones((3, 3))
    s[0, 1] = s[1, 0] = np.inf
    grid = grid_from_slowness(s)
    z = np.arange(9.0).reshape(3, 3)
    line = np.array([(0.0, 0.0), (0.5, 0.5)])
    into = slope_polyline_walk(line, grid, z, (1.0, 1.0), 1.0, 10.0, False)
    assert into.blocked and into.blocked_reason == "diagonal_squeeze"
    assert cell_at(*into.position, s.shape) == (0, 0) and into.position[0] < 0.5
    assert slope_polyline_walk(line, grid, z, (1.0, 1.0), 1.0, 10.0, True).reached_destination
    back = np.array([(2.0, 2.0), (0.5, 0.5)])  # from the corner's own cell: no squeeze
    assert slope_polyline_walk(back, grid, z, (1.0, 1.0), 1.0, 10.0, False).reached_destination
