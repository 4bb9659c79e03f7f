"""Landmark tables customised to changed costs (:mod:`service.engine.landmark_repair`).

Random rasters (NO-GO specks, walls, diagonal chains, mazes, non-square pixels) change in
a random block: costs raised, lowered, cells turned NO-GO or opened (joining regions,
some too small for landmarks). The customised tables must be 1-Lipschitz on every step
of the new raster with a row wherever a neighbour has one, equal ``(1 - kappa)`` times
the distances from the same landmarks over the cheaper of the two rasters (to within
the build's own shrink: as tight as that graph allows, not merely safe), and A* with
them must find the reference's cost, both corner modes, before and after a second change.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.engine.grid import grid_from_slowness
from service.engine.landmark_repair import repair_landmarks
from service.engine.landmarks import build_landmarks, lipschitz_violations
from service.engine.reference import reference_cost_distance, reference_least_cost
from service.engine.route import find_path
from service.errors import NoRoute
from tests.engine.test_alt import labels_of
from tests.engine.test_route import rasters

PROPS = settings(
    max_examples=int(os.environ.get("PROPS_EXAMPLES", "200")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


@st.composite
def changes(draw, s):
    """``s`` changed in one block: ``raise``, ``lower``, ``close`` (NO-GO), ``open``
    (passable at slowness 1), or ``mixed`` (each cell at random)."""
    rows, cols = s.shape
    r0, c0 = draw(st.integers(0, rows - 1)), draw(st.integers(0, cols - 1))
    r1, c1 = draw(st.integers(r0 + 1, rows)), draw(st.integers(c0 + 1, cols))
    kind = draw(st.sampled_from(["raise", "lower", "close", "open", "mixed"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    out = s.copy()
    block = out[r0:r1, c0:c1]
    if kind == "raise":
        block *= 1.0 + rng.random(block.shape) * 3
    elif kind == "lower":
        block[:] = np.where(np.isinf(block), block, 1.0 + (block - 1.0) * rng.random(block.shape))
    elif kind == "close":
        block[rng.random(block.shape) < 0.6] = np.inf
    elif kind == "open":
        block[:] = 1.0
    else:
        pick = rng.random(block.shape)
        fresh = 1.0 + rng.random(block.shape) * 8
        block[:] = np.where(pick < 0.2, np.inf, np.where(pick < 0.9, fresh, block))
    return out


def assert_tight(tables, row_of, cells, kappa, low, res):
    """Each slot: ``(1 - kappa)`` x the multi-source distance over ``low`` from that slot's
    landmarks, in every cell with a row (float32 rounding allowed)."""
    cols = low.shape[1]
    for slot in range(tables.shape[1]):
        sources = [tuple(int(x) for x in cell) for cell in cells[slot] if cell[0] >= 0]
        want = np.array(reference_cost_distance(low, sources, res, True))
        for v in range(low.size):
            row = v if row_of.size == 0 else row_of[v]
            if row < 0 or math.isinf(low.flat[v]):
                continue
            expected = (1.0 - kappa) * want.flat[v]
            got = float(tables[row, slot])
            if math.isinf(expected):
                assert math.isinf(got), (v, slot, got)
            else:
                # (the build may shrink a column by less than kappa: within 2 kappa)
                assert got == pytest.approx(expected, rel=2 * kappa + 1e-6, abs=1e-6), (v, slot)
                assert got <= want.flat[v] * (1 + 1e-12)
    assert cols  # (the raster was not empty)


def assert_routes(s, grid, marks, res, start, dest):
    for cut in (False, True):
        expected = reference_least_cost(s, start, dest, res, cut)
        if not (np.isfinite(s[start]) and np.isfinite(s[dest])) or math.isinf(expected):
            with pytest.raises(NoRoute):
                find_path(grid, start, dest, res, cut, landmarks=marks)
            continue
        found = find_path(grid, start, dest, res, cut, landmarks=marks)
        assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)


@PROPS
@given(rasters(max_side=12), st.data(), st.integers(1, 5), st.booleans(), st.sampled_from([1, 6]))
def test_customised_tables_serve_the_changed_raster(case, data, count, compact, min_region):
    s, start, dest, res = case
    before = grid_from_slowness(s)
    old = build_landmarks(before, res, labels_of(s), count, min_region, compact=compact)
    if old is None:
        return
    assert old.kappa == 0.0 or old.kappa < 1e-3
    t1 = data.draw(changes(s))
    grid = grid_from_slowness(t1)
    new = repair_landmarks(old, before, grid, res)
    assert new is not None
    listed = repair_landmarks(old, before, grid, res, cells=np.flatnonzero(t1 != s))
    assert np.array_equal(listed.tables, new.tables) and np.array_equal(listed.row_of, new.row_of)
    assert lipschitz_violations(new.tables, grid, res, new.row_of) == 0
    assert_tight(new.tables, new.row_of, old.cells, old.kappa, np.minimum(s, t1), res)
    assert_routes(t1, grid, new, res, start, dest)
    # a second change on top of the first: from the customised tables
    t2 = data.draw(changes(t1))
    again = repair_landmarks(new, grid, grid_from_slowness(t2), res)
    assert lipschitz_violations(again.tables, grid_from_slowness(t2), res, again.row_of) == 0
    assert_routes(t2, grid_from_slowness(t2), again, res, start, dest)


def test_unchanged_or_raised_costs_keep_the_tables():
    rng = np.random.default_rng(3)
    s = 1.0 + rng.random((20, 30)) * 4
    grid = grid_from_slowness(s)
    old = build_landmarks(grid, (10.0, 10.0), labels_of(s), 4, 1)
    same = repair_landmarks(old, grid, grid_from_slowness(s.copy()), (10.0, 10.0))
    assert same.tables is old.tables and same.row_of is old.row_of
    t = s.copy()
    t[5:9, 5:9] *= 3  # raised only: the same tables
    assert repair_landmarks(old, grid, grid_from_slowness(t), (10.0, 10.0)).tables is old.tables
    t[0, 0] = 1.0  # one cell cheaper: a copy, lowered
    made = repair_landmarks(old, grid, grid_from_slowness(t), (10.0, 10.0))
    assert made.tables is not old.tables and (made.tables <= old.tables).all()


def test_a_road_across_a_lake_joins_a_region_without_landmarks():
    """A small island (below ``min_region``: no rows) joined to the mainland by a new
    causeway: its cells get rows, and the bounds are finite and consistent there."""
    s = np.ones((9, 12))
    s[:, 5:8] = np.inf  # a lake; the island is columns 8..11 of rows 3..5
    s[:3, 8:] = s[6:, 8:] = np.inf
    old_grid = grid_from_slowness(s)
    old = build_landmarks(old_grid, (1.0, 1.0), labels_of(s), 2, 20, compact=True)
    assert (old.row_of.reshape(s.shape)[3:6, 8:] == -1).all()
    t = s.copy()
    t[4, 5:8] = 1.0  # the causeway
    grid = grid_from_slowness(t)
    new = repair_landmarks(old, old_grid, grid, (1.0, 1.0))
    rows = new.row_of.reshape(s.shape)
    assert (rows[3:6, 8:] >= 0).all() and (rows[4, 5:8] >= 0).all()
    assert np.isfinite(new.tables[rows[4, 11]]).all()
    assert lipschitz_violations(new.tables, grid, (1.0, 1.0), new.row_of) == 0
    assert_routes(t, grid, new, (1.0, 1.0), (0, 0), (4, 11))


def test_other_shapes_are_rebuilt():
    s = np.ones((4, 4))
    grid = grid_from_slowness(s)
    old = build_landmarks(grid, (1.0, 1.0), labels_of(s), 1, 1)
    assert repair_landmarks(old, grid, grid_from_slowness(np.ones((4, 5))), (1.0, 1.0)) is None
