"""A time step read off a cached tree in one call equals, to the bit, the router's lookup
followed by the walk (``Router.path(search=False)`` then ``polyline_walk``), which the
position tests hold to the plain references; and it answers nothing they would not."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from service.engine.cached_walk import walk_cached
from service.engine.reference_points import cell_at
from service.engine.router import SearchNeeded
from service.engine.walk import polyline_walk
from service.errors import NoRoute
from tests.ops.test_positions import PROPS, point_in, router_of, worlds


def _separately(router, p, q, cut, vmax, step):
    try:
        route = router.path(p, q, cut, search=False)
    except SearchNeeded:
        return None
    return route, polyline_walk(route.polyline, router.grid, router.sampling, vmax, step, cut)


def _same(got, expected) -> None:
    assert (got is None) == (expected is None)
    if got is None:
        return
    (route, walked), (route_0, walked_0) = got, expected
    assert route.cost == route_0.cost and route.method == route_0.method == "reuse"
    assert np.array_equal(route.cells, route_0.cells)
    assert np.array_equal(route.points, route_0.points)
    assert walked == walked_0  # every field, exactly


@PROPS
@given(
    worlds(),
    st.data(),
    st.booleans(),
    st.floats(0.1, 5.0),
    st.sampled_from([0.0, 0.5, 3.0, 40.0]),
    st.sampled_from([0, 2]),
)
def test_one_call_equals_the_lookup_then_the_walk(world, data, cut, vmax, step, landmarks):
    s, sampling = world
    router = router_of(s, sampling, landmarks=landmarks)
    p, q = point_in(data.draw, s), point_in(data.draw, s)
    try:
        first = router.path(p, q, cut)  # the search that saves the tree
    except NoRoute:
        assert walk_cached(router, p, q, cut, vmax, step) is None
        return
    walked = polyline_walk(first.polyline, router.grid, sampling, vmax, step, cut)
    starts = [
        p,  # the start of the search: on the tree
        walked.position,  # where the unit stands after a step: on a segment of the route
        point_in(data.draw, s, passable=False),  # anywhere: a hit, a miss, NO-GO
        tuple(float(v) for v in cell_at(*p, s.shape)),  # a centre
    ]
    for start in starts:
        expected = None
        if math.isfinite(s[cell_at(start[0], start[1], s.shape)]):
            expected = _separately(router, start, q, cut, vmax, step)
        _same(walk_cached(router, start, q, cut, vmax, step), expected)
    # the hint it leaves on the saved path does not change a later answer
    _same(walk_cached(router, p, q, cut, vmax, step), _separately(router, p, q, cut, vmax, step))


def test_nothing_cached_and_no_cache_answer_none():
    s = np.ones((6, 6))
    router = router_of(s, (1.0, 1.0))
    assert walk_cached(router, (0.0, 0.0), (5.0, 5.0), False, 1.0, 1.0) is None
    router.path((0.0, 0.0), (5.0, 5.0), False)
    assert walk_cached(router, (0.0, 0.0), (5.0, 5.0), True, 1.0, 1.0) is None  # other mode
    assert walk_cached(router, (0.2, 0.1), (5.0, 5.0), False, 1.0, 1.0) is not None
    router.cache.max_bytes = 0
    assert walk_cached(router, (0.2, 0.1), (5.0, 5.0), False, 1.0, 1.0) is None
