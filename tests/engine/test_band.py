"""Trees grown past their start (``RouterConfig.band_cells``): as exact as fresh searches.

A search that settles its start goes on to its start's key plus a band
(:func:`service.engine.points.settle_band`), so the tree it leaves also settles cells
around the path. Held here against the plain references: every cell the tree settled
has its exact cost, the frontier bound it saves is a lower bound of every other cell's
cost, and any later start (random points, points on a centre-to-centre segment, points
along the walked route) is answered as a fresh search answers it, in either mode and on
another grid with the same destination.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from service.engine.grid import grid_from_slowness
from service.engine.reference_points import cell_at, plain_segment_cost, reference_point_route
from service.engine.route import find_path
from service.engine.router import Router, RouterConfig
from service.errors import NoRoute
from tests.ops.test_positions import PROPS, labels, point_in, worlds

BANDS = [0.5, 2.0, 6.0, 1000.0]


def router_of(s, sampling, band_cells, landmarks=0) -> Router:
    config = RouterConfig(
        landmarks=landmarks, landmark_min_cells=0, landmark_min_region=1, band_cells=band_cells
    )
    router = Router(grid_from_slowness(s), sampling, labels(s), config)
    if landmarks:
        router.preprocess()
    return router


def on_segment(draw, s):
    """A point strictly inside the segment between a cell centre and a neighbour's."""
    rows, cols = s.shape
    r, c = draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1))
    dr, dc = draw(st.sampled_from([(0, 1), (1, 0), (1, 1), (1, -1)]))
    if not (0 <= r + dr < rows and 0 <= c + dc < cols):
        dr, dc = -dr, -dc
    if not (0 <= r + dr < rows and 0 <= c + dc < cols):
        return float(r), float(c)
    t = draw(st.sampled_from([0.5, 0.25, draw(st.floats(0.01, 0.99))]))
    return r + t * dr, c + t * dc


def passable(s, p) -> bool:
    return bool(math.isfinite(s[cell_at(p[0], p[1], s.shape)]))


def fresh_cost(s, sampling, p, q, cut) -> float:
    try:
        return find_path(grid_from_slowness(s), p, q, sampling, cut).cost
    except NoRoute:
        return math.inf


def assert_answers_as_fresh(router, s, sampling, p, q, cut):
    expected = reference_point_route(s, p, q, sampling, cut)
    try:
        found = router.path(p, q, cut)
    except NoRoute:
        assert expected == math.inf
        return None
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert found.cost == pytest.approx(fresh_cost(s, sampling, p, q, cut), rel=1e-9, abs=1e-12)
    line = found.polyline
    assert tuple(line[0]) == p and tuple(line[-1]) == q
    pieces = [plain_segment_cost(a, b, s, sampling, cut) for a, b in zip(line[:-1], line[1:])]
    assert sum(pieces) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    return found


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from(BANDS), st.sampled_from([0, 4]))
def test_a_banded_tree_answers_every_start_as_a_fresh_search(world, data, cut, band, marks):
    s, sampling = world
    router = router_of(s, sampling, band, marks)
    q = point_in(data.draw, s)
    first = assert_answers_as_fresh(router, s, sampling, point_in(data.draw, s), q, cut)
    starts = [point_in(data.draw, s) for _ in range(3)]
    starts += [on_segment(data.draw, s) for _ in range(3)]
    if first is not None and len(first.polyline) > 1:  # where a unit walking it will be
        line = first.polyline
        k = data.draw(st.integers(0, len(line) - 2))
        t = data.draw(st.floats(0.0, 1.0))
        starts.append(tuple(float(v) for v in line[k] + t * (line[k + 1] - line[k])))
    for p in starts:
        if passable(s, p):
            assert_answers_as_fresh(router, s, sampling, p, q, cut)
    # The other mode's tree toward the same point is its own (another key).
    other = point_in(data.draw, s)
    assert_answers_as_fresh(router, s, sampling, other, q, not cut)
    assert router.cache.stats()["bytes"] <= router.cache.max_bytes


@PROPS
@given(worlds(max_side=7), st.data(), st.booleans(), st.sampled_from(BANDS))
def test_a_banded_tree_is_exact_where_settled_and_bounded_elsewhere(world, data, cut, band):
    """Settled cells carry their exact cost to the root; the saved frontier bound is at
    most the exact cost of every cell the tree did not settle."""
    s, sampling = world
    router = router_of(s, sampling, band)
    p, q = point_in(data.draw, s), point_in(data.draw, s)
    try:
        router.path(p, q, cut)
    except NoRoute:
        return
    tree = router.cache.get((q, cut))
    if tree is None or not tree.resumable:
        return
    rows, cols = s.shape
    qr, qc = cell_at(q[0], q[1], s.shape)

    def graph_cost(v: int) -> float | None:
        """The reference cost from cell ``v``'s centre over the graph (``None`` next to
        ``q``'s cell, where the reference also counts the direct segment)."""
        r, c = divmod(v, cols)
        if abs(r - qr) <= 1 and abs(c - qc) <= 1:
            return None
        return reference_point_route(s, (float(r), float(c)), q, sampling, cut)

    closed = (tree.flag & 16) != 0
    for i in np.flatnonzero(closed):
        exact = graph_cost(int(tree.ids[i]))
        if exact is not None:
            assert tree.g[i] == pytest.approx(exact, rel=1e-9, abs=1e-12)
    loose = np.setdiff1d(np.arange(rows * cols), tree.ids[closed])
    loose = loose[np.isfinite(s.ravel()[loose])]
    if loose.size and tree.bound is not None:
        low = tree.bound(loose)
        assert np.allclose(low, tree.bound.reference(loose), rtol=1e-12, atol=1e-12)
        for v, b in zip(loose.tolist(), low.tolist()):
            exact = graph_cost(v)
            if exact is not None:
                assert b <= exact * (1 + 1e-9) + 1e-9


@PROPS
@given(worlds(), st.data(), st.booleans(), st.sampled_from(BANDS))
def test_a_tree_of_one_grid_never_answers_for_another(world, data, cut, band):
    """Two grids (a raster and a scenario of it: each has its own router) with the same
    destination: each answers from its own trees, exactly."""
    s, sampling = world
    changed = s.copy()
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    changed[rng.random(s.shape) < 0.3] = np.inf
    changed[rng.random(s.shape) < 0.3] *= 3.0
    q = point_in(data.draw, s)
    routers = [(s, router_of(s, sampling, band)), (changed, router_of(changed, sampling, band))]
    for p in [point_in(data.draw, s) for _ in range(3)]:
        for grid_s, router in routers:
            if passable(grid_s, p) and passable(grid_s, q):
                assert_answers_as_fresh(router, grid_s, sampling, p, q, cut)


def test_the_band_settles_more_and_a_walk_along_it_needs_no_search():
    rng = np.random.default_rng(11)
    s = 1.0 + rng.random((60, 60)) * 2.0
    plain, banded = router_of(s, (10.0, 10.0), 0.0), router_of(s, (10.0, 10.0), 3.0)
    p, q = (5.3, 4.8), (54.0, 52.0)
    routes = [r.path(p, q, False) for r in (plain, banded)]
    assert routes[0].cost == routes[1].cost
    assert routes[0].polyline.tolist() == routes[1].polyline.tolist()  # the same answer
    assert routes[0].expanded == routes[1].expanded  # the band is not counted
    trees = [r.cache.get((q, False)) for r in (plain, banded)]
    assert trees[1].ids.size > trees[0].ids.size
    assert trees[1].bound.frontier > trees[0].bound.frontier
    # A unit pushed a cell off its route: the band has it.
    line = routes[1].polyline
    off = (float(line[6][0]) + 0.6, float(line[6][1]) - 0.4)
    again = banded.path(off, q, False)
    assert again.method == "reuse"
    assert again.cost == pytest.approx(reference_point_route(s, off, q, (10.0, 10.0)), rel=1e-9)


def test_a_band_that_settles_the_whole_region_still_says_no_route():
    """A band that ran dry saves the frontier ``inf`` (all else is unreachable): a start
    beyond NO-GO is then proven unreachable, and that is a search's NoRoute, not an
    answer of infinite cost (even where the direct segment is blocked too)."""
    s = np.ones((5, 7))
    s[:, 3] = np.inf  # a wall: columns 0-2 and 4-6 are two regions
    router = router_of(s, (1.0, 1.0), 1000.0)
    router.path((0.0, 0.0), (4.0, 2.0), False)
    tree = router.cache.get(((4.0, 2.0), False))
    assert tree.bound.frontier == math.inf
    for start in [(2.0, 5.0), (4.0, 4.0), (3.6, 4.2)]:
        with pytest.raises(NoRoute):
            router.path(start, (4.0, 2.0), False)
    assert router.path((2.0, 1.0), (4.0, 2.0), False).method == "reuse"
