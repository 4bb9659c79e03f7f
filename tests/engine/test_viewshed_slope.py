"""Viewsheds, exposure-weighted routes and slope-true distance against plain references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.engine.grid import Grid, grid_from_slowness
from service.engine.reference import (
    reference_least_cost,
    reference_least_cost_3d,
    reference_time_step,
)
from service.engine.resistance import time_step_walk
from service.engine.route import find_path
from service.engine.slope import find_path_3d, step_lengths
from service.engine.viewshed import add_viewshed, exposed_grid, reference_visible
from service.errors import NoRoute

#: Where the sight line's clearance is below this (m), rounding may decide either way.
GRAZING_M = 1e-9


def viewshed(elevation, observer, sampling=(1.0, 1.0), eye=2.0, target=0.0, range_m=1e9):
    visible = np.zeros(elevation.shape, dtype=bool)
    add_viewshed(visible, elevation, observer, sampling, eye, target, range_m)
    return visible


# -- viewshed -------------------------------------------------------------------------


def test_flat_ground_is_all_visible_within_range():
    seen = viewshed(np.zeros((9, 9), dtype=np.float32), (4, 4), (10.0, 10.0), range_m=30.0)
    rows, cols = np.indices((9, 9))
    within = np.hypot((rows - 4) * 10.0, (cols - 4) * 10.0) <= 30.0
    assert (seen == within).all() and not within.all()


def test_a_ridge_hides_what_lies_behind_it():
    ground = np.zeros((5, 9), dtype=np.float32)
    ground[:, 3] = 10.0  # a wall 10 m high in column 3, observer eye 2 m at col 0
    seen = viewshed(ground, (2, 0), eye=2.0, target=1.0)
    assert seen[:, :4].all()  # up to and including the ridge
    assert not seen[:, 4:].any()
    # From 30 m up the eye looks over the ridge: the far ground comes into view.
    high = viewshed(ground, (2, 0), eye=30.0, target=1.0)
    assert high[2, 8] and not high[2, 4]  # just behind the wall stays hidden


def test_unknown_elevation_is_not_visible_and_does_not_block():
    ground = np.zeros((3, 5), dtype=np.float32)
    ground[1, 2] = np.nan
    seen = viewshed(ground, (1, 0))
    assert not seen[1, 2] and seen[1, 4]
    with pytest.raises(ValueError, match="no known elevation"):
        viewshed(ground, (1, 2))


def test_union_over_observers_keeps_earlier_marks():
    ground = np.zeros((5, 9), dtype=np.float32)
    ground[:, 4] = 50.0
    seen = np.zeros(ground.shape, dtype=bool)
    add_viewshed(seen, ground, (2, 0), (1.0, 1.0), 2.0, 0.0, 1e9)
    add_viewshed(seen, ground, (2, 8), (1.0, 1.0), 2.0, 0.0, 1e9)
    assert seen.all()


@st.composite
def dems(draw):
    rows, cols = draw(st.integers(1, 9)), draw(st.integers(1, 9))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["rough", "terraced", "ridge"]))
    z = rng.uniform(0, 30, (rows, cols))
    if kind == "terraced":
        z = np.round(z / 10) * 10  # flat stretches: grazing lines everywhere
    elif kind == "ridge":
        z = np.zeros((rows, cols))
        z[:, cols // 2] = rng.uniform(0, 20)
    if draw(st.booleans()):
        z[rng.random((rows, cols)) < 0.1] = np.nan
    observer = (int(rng.integers(rows)), int(rng.integers(cols)))
    if math.isnan(z[observer]):
        z[observer] = 5.0
    sampling = draw(st.sampled_from([(1.0, 1.0), (10.0, 10.0), (10.0, 25.0)]))
    eye, target = draw(st.sampled_from([0.0, 1.5, 10.0])), draw(st.sampled_from([0.0, 2.0]))
    range_m = draw(st.sampled_from([1e9, 4.0 * sampling[0]]))
    return z.astype(np.float32), observer, sampling, eye, target, range_m


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=dems())
def test_viewshed_matches_the_line_of_sight_reference(case):
    z, observer, sampling, eye, target, range_m = case
    seen = viewshed(z, observer, sampling, eye, target, range_m)
    for r in range(z.shape[0]):
        for c in range(z.shape[1]):
            want, margin = reference_visible(
                z.tolist(), observer, (r, c), sampling, eye, target, range_m
            )
            if abs(margin) > GRAZING_M:
                assert seen[r, c] == want, ((r, c), margin)


def dense_clearance(z, observer, target, eye, target_height, per_cell=64):
    """Least clearance of the sight line over bilinear terrain sampled densely anywhere
    along it (not only where it crosses centre rows and columns)."""
    (r0, c0), (r1, c1) = observer, target
    z0, zt = float(z[observer]) + eye, float(z[target]) + target_height
    steps = per_cell * max(abs(r1 - r0), abs(c1 - c0), 1)
    least = math.inf
    for i in range(1, steps):
        t = i / steps
        r, c = r0 + t * (r1 - r0), c0 + t * (c1 - c0)
        lr, lc = min(int(r), z.shape[0] - 2), min(int(c), z.shape[1] - 2)
        fr, fc = r - lr, c - lc
        ground = (
            (1 - fr) * (1 - fc) * z[lr, lc]
            + (1 - fr) * fc * z[lr, lc + 1]
            + fr * (1 - fc) * z[lr + 1, lc]
            + fr * fc * z[lr + 1, lc + 1]
        )
        least = min(least, z0 + t * (zt - z0) - ground)
    return least


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(2, 8), cols=st.integers(2, 8))
def test_viewshed_agrees_with_dense_sampling_outside_a_band(seed, rows, cols):
    """Dense bilinear sampling sees the terrain between centre lines too, where a saddle
    can rise above the lines' interpolation: so it may block what R3 sees, never the
    reverse, beyond a band of (steepest rise per cell) / samples per cell."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0, 10, (rows, cols))
    observer = (int(rng.integers(rows)), int(rng.integers(cols)))
    seen = viewshed(z.astype(np.float32), observer, eye=2.0, target=1.0)
    band = 2 * 10.0 / 64 + 1e-6
    for r in range(rows):
        for c in range(cols):
            clearance = dense_clearance(
                z.astype(np.float32).astype(np.float64), observer, (r, c), 2.0, 1.0
            )
            if clearance > band:
                assert seen[r, c], ((r, c), clearance)


# -- exposure-weighted routing -------------------------------------------------------


@st.composite
def exposure_cases(draw):
    rows, cols = draw(st.integers(2, 9)), draw(st.integers(2, 9))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    slowness = 1.0 / (1.0 - rng.integers(0, 60, (rows, cols)) / 90.0)
    slowness[rng.random((rows, cols)) < 0.2] = np.inf
    start, dest = (0, 0), (rows - 1, cols - 1)
    slowness[start] = slowness[dest] = 1.0
    visible = rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.3, 0.8]))
    weight = draw(st.sampled_from([0.0, 1.0, 5.0, 100.0]))
    return slowness, visible, weight, start, dest, draw(st.booleans())


@settings(max_examples=150, deadline=None)
@given(case=exposure_cases())
def test_concealed_search_is_exact_on_the_weighted_slowness(case):
    slowness, visible, weight, start, dest, cut = case
    grid = grid_from_slowness(slowness)
    codes, lut = exposed_grid(grid.codes, grid.lut, visible, weight)
    assert np.array_equal(lut[codes], np.where(visible, slowness * (1 + weight), slowness))
    weighted = np.where(visible, slowness * (1 + weight), slowness)
    want = reference_least_cost(weighted, start, dest, (10.0, 10.0), cut)
    if math.isinf(want):
        with pytest.raises(NoRoute):
            find_path(Grid(codes, lut), start, dest, (10.0, 10.0), cut)
        return
    found = find_path(Grid(codes, lut), start, dest, (10.0, 10.0), cut)
    assert found.cost == pytest.approx(want, rel=1e-12)


def test_exposed_grid_refuses_a_negative_weight():
    grid = grid_from_slowness(np.ones((2, 2)))
    with pytest.raises(ValueError, match="exposure_weight"):
        exposed_grid(grid.codes, grid.lut, np.zeros((2, 2), bool), -1.0)


# -- slope-true distance -------------------------------------------------------------


def test_a_steady_slope_lengthens_each_step_by_one_over_cos():
    z = np.tile(np.arange(6, dtype=np.float32) * 5.0, (1, 1))  # 5 m up each 10 m cell
    found = find_path_3d(
        grid_from_slowness(np.ones((1, 6))), z, (0, 0), (0, 5), (10.0, 10.0), False
    )
    assert found.cost == pytest.approx(5 * math.hypot(10.0, 5.0), rel=1e-12)
    assert step_lengths(found.cells, (10.0, 10.0), z) == pytest.approx([math.hypot(10, 5)] * 5)


def test_slope_distance_goes_round_a_hill_it_would_cross_on_the_flat():
    z = np.zeros((3, 5), dtype=np.float32)
    z[:2, 2] = 100.0  # a steep hill on the straight line; a way round at row 2
    grid = grid_from_slowness(np.ones((3, 5)))
    flat = find_path(grid, (0, 0), (0, 4), (10.0, 10.0), False)
    steep = find_path_3d(grid, z, (0, 0), (0, 4), (10.0, 10.0), False)
    assert flat.cells[:, 0].max() < 2 and steep.cells[:, 0].max() == 2


@st.composite
def slope_cases(draw):
    rows, cols = draw(st.integers(1, 8)), draw(st.integers(1, 8))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    slowness = 1.0 / (1.0 - rng.integers(0, 60, (rows, cols)) / 90.0)
    slowness[rng.random((rows, cols)) < 0.25] = np.inf
    z = rng.uniform(0, draw(st.sampled_from([0.0, 5.0, 50.0])), (rows, cols))
    z[rng.random((rows, cols)) < 0.1] = np.nan
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    dest = (int(rng.integers(rows)), int(rng.integers(cols)))
    slowness[start] = slowness[dest] = 1.0
    sampling = draw(st.sampled_from([(1.0, 1.0), (10.0, 10.0), (10.0, 20.0)]))
    return slowness, z.astype(np.float32), start, dest, sampling, draw(st.booleans())


@settings(max_examples=200, deadline=None)
@given(case=slope_cases())
def test_slope_search_equals_the_3d_reference(case):
    slowness, z, start, dest, sampling, cut = case
    want = reference_least_cost_3d(slowness, z, start, dest, sampling, cut)
    grid = grid_from_slowness(slowness)
    if math.isinf(want):
        with pytest.raises(NoRoute):
            find_path_3d(grid, z, start, dest, sampling, cut)
        return
    found = find_path_3d(grid, z, start, dest, sampling, cut)
    assert found.cost == pytest.approx(want, rel=1e-12, abs=1e-12)
    lengths = step_lengths(found.cells, sampling, z)
    s = slowness[found.cells[:, 0], found.cells[:, 1]]
    assert float((lengths * (s[:-1] + s[1:]) / 2).sum()) == pytest.approx(want, rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(case=slope_cases(), step=st.sampled_from([0.5, 7.0, 60.0, 1e4]))
def test_slope_walk_equals_the_reference_walk_on_stretched_cells(case, step):
    """The 3-D walk of a straight run along one row is the planar walk on cells as long
    as each 3-D step: the reference walk checks it with that sampling."""
    slowness, _, _, _, sampling, cut = case
    cols = slowness.shape[1]
    z = np.zeros(slowness.shape, dtype=np.float32)
    z[0, :] = np.arange(cols) * 3.0  # an even climb: every step the same 3-D length
    cells = np.array([(0, c) for c in range(cols)])
    got = time_step_walk(cells, slowness, sampling, 4.0, step, cut, elevation=z)
    stretched = (sampling[0], math.hypot(sampling[1], 3.0))
    want = reference_time_step(cells, slowness, stretched, 4.0, step, cut)
    assert (got.distance_m, got.time_s) == pytest.approx(want[:2], rel=1e-12, abs=1e-12)
    assert (got.blocked, got.reached_destination) == want[2:]
