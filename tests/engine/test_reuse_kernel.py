"""The compiled cached step (``engine/reuse_kernel.py``) against its NumPy references.

Trees are real: a router searches from one random point toward a destination, then
other starts are looked up in the tree it saved (settled, on the path, off it, bounded
by the frontier or not), with and without landmark tables. Lookups, frontier bounds and
polylines must equal the plain versions exactly (the same arrays, the same floats).
"""

from __future__ import annotations

import numpy as np
from hypothesis import event, given
from hypothesis import strategies as st

from service.engine import points
from service.engine.grid import grid_from_slowness
from service.engine.reuse import FrontierBound, polyline
from service.errors import NoRoute
from tests.ops.test_positions import PROPS, point_in, router_of, worlds


def saved_tree(data, s, sampling, cut, landmarks):
    """A router holding the tree of one search toward a random destination ``q``."""
    router = router_of(s, sampling, landmarks=landmarks)
    first, q = point_in(data.draw, s), point_in(data.draw, s)
    try:
        router.path(first, q, cut)
    except NoRoute:
        return router, q, None
    ends = points.ends_of(router.grid, first, q, sampling, cut)
    return router, q, router.cache.get((ends.dest, cut))


def same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    return a[0].dtype == b[0].dtype and np.array_equal(a[0], b[0]) and a[1] == b[1]


@PROPS
@given(worlds(max_side=12), st.data(), st.booleans(), st.sampled_from([0, 3]))
def test_lookups_equal_the_reference(world, data, cut, landmarks):
    s, sampling = world
    router, q, tree = saved_tree(data, s, sampling, cut, landmarks)
    if tree is None:
        return
    cols = s.shape[1]
    for _ in range(6):
        p = point_in(data.draw, s, passable=False)
        if data.draw(st.booleans()):  # a cell centre: the one-settled-cell branch
            p = (float(round(p[0])), float(round(p[1])))
            p = (min(max(p[0], 0.0), s.shape[0] - 1.0), min(max(p[1], 0.0), cols - 1.0))
        ends = points.ends_of(router.grid, p, q, sampling, cut)
        got = tree.lookup_point(ends, cols)
        assert same(got, tree.lookup_point_reference(ends, cols))
        settled = [tree.settled_index(int(e)) >= 0 for e in ends.start_ids]
        event("miss" if got is None else "direct" if got[0].size == 0 else "chain")
        event("all entries settled" if all(settled) else "some unsettled")


@PROPS
@given(worlds(max_side=12), st.data(), st.booleans(), st.sampled_from([0, 3]))
def test_frontier_bounds_equal_the_reference(world, data, cut, landmarks):
    s, sampling = world
    _, _, tree = saved_tree(data, s, sampling, cut, landmarks)
    if tree is None or tree.bound is None:
        return
    assert isinstance(tree.bound, FrontierBound)
    n = s.size
    ids = np.array(data.draw(st.lists(st.integers(0, n - 1), max_size=12)), dtype=np.int64)
    assert np.array_equal(tree.bound(ids), tree.bound.reference(ids))


@PROPS
@given(worlds(max_side=12), st.data())
def test_polylines_equal_the_reference(world, data):
    s, sampling = world
    rows, cols = s.shape
    p, q = point_in(data.draw, s, passable=False), point_in(data.draw, s, passable=False)
    ends = points.ends_of(grid_from_slowness(s), p, q, sampling, False)
    cells = data.draw(st.lists(st.integers(0, rows * cols - 1), max_size=10))
    a = ends.start_cell[0] * cols + ends.start_cell[1]
    b = ends.dest_cell[0] * cols + ends.dest_cell[1]
    chain = np.array(data.draw(st.sampled_from([cells, [a, *cells], [*cells, b], [a, a, b]])))
    chain = chain.astype(np.int64)
    fast, plain = polyline(ends, chain, cols), points.polyline(ends, chain, cols)
    for f, r in zip(fast, plain):
        assert f.dtype == r.dtype and np.array_equal(f, r)
