"""ALT, plain Dijkstra and the reuse cache: held equal to the references on random rasters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage
from skimage.graph import MCP_Geometric

from service.engine.grid import grid_from_slowness
from service.engine.landmarks import build_landmarks, choose_landmarks, lipschitz_violations
from service.engine.line import blocked_steps
from service.engine.reference import path_cost, reference_least_cost
from service.engine.route import find_path
from service.engine.router import Router, RouterConfig
from service.engine.window import windowed_path
from service.errors import NoRoute, RequestTooLarge
from tests.engine.test_route import rasters

EIGHT = np.ones((3, 3), dtype=bool)


def labels_of(s: np.ndarray) -> np.ndarray:
    return ndimage.label(np.isfinite(s), structure=EIGHT)[0].astype(np.int32)


def assert_valid_path(cells, s, start, dest, res, corner_cutting, cost):
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(dest)
    assert np.abs(np.diff(cells, axis=0)).max(initial=1) <= 1
    assert not blocked_steps(cells, np.isinf(s), corner_cutting).any()
    assert path_cost(cells, s, res) == pytest.approx(cost, rel=1e-9, abs=1e-12)


def skimage_cost(s, start, dest, res) -> float:
    finite = np.where(np.isinf(s), 1e12, s)
    costs, _ = MCP_Geometric(finite, fully_connected=True, sampling=res).find_costs([start], [dest])
    return float(costs[dest])


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rasters(max_side=18),
    st.booleans(),
    st.integers(1, 8),
    st.booleans(),
    st.sampled_from([1, 6]),
    st.sampled_from(["farthest", "rim"]),
    st.sampled_from([1, 2, 3]),
)
def test_alt_and_dijkstra_equal_the_references(
    case, corner_cutting, count, compact, min_region, selection, threads
):
    s, start, dest, res = case
    grid = grid_from_slowness(s)
    marks = build_landmarks(
        grid,
        res,
        labels_of(s),
        count,
        min_region,
        compact=compact,
        selection=selection,
        threads=threads,
    )
    if marks is None:  # no region as large as min_region
        assert (np.bincount(labels_of(s).ravel())[1:] < min_region).all()
        marks_kwargs = []
    else:
        assert marks.count == count and (marks.row_of.size > 0) == compact
        assert lipschitz_violations(marks.tables, grid, res, marks.row_of) == 0
        marks_kwargs = [{"landmarks": marks}]
    expected = reference_least_cost(s, start, dest, res, corner_cutting)
    for kwargs in (*marks_kwargs, {"heuristic": False}, {}):
        if math.isinf(expected):
            with pytest.raises(NoRoute):
                find_path(grid, start, dest, res, corner_cutting, **kwargs)
            continue
        found = find_path(grid, start, dest, res, corner_cutting, **kwargs)
        assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert_valid_path(found.cells, s, start, dest, res, corner_cutting, found.cost)
    if corner_cutting and not math.isinf(expected) and skimage_cost(s, start, dest, res) < 1e11:
        assert expected == pytest.approx(skimage_cost(s, start, dest, res), rel=1e-9)


def test_lipschitz_check_catches_a_bad_table():
    s = np.ones((6, 6))
    grid = grid_from_slowness(s)
    marks = build_landmarks(grid, (1.0, 1.0), labels_of(s), 2, min_region=1, compact=False)
    tables = marks.tables.copy()
    assert lipschitz_violations(tables, grid, (1.0, 1.0)) == 0
    tables[14, 1] += 1.5  # one cell claims to be farther than a step allows
    assert lipschitz_violations(tables, grid, (1.0, 1.0)) > 0


def test_compact_tables_skip_sea_and_small_islands():
    s = np.full((30, 30), math.inf)
    s[2:20, 2:20] = 1.0  # a big island
    s[25, 25] = 1.0  # a one-cell islet: no landmarks
    grid = grid_from_slowness(s)
    marks = build_landmarks(grid, (1.0, 1.0), labels_of(s), 4, min_region=10)
    assert marks.row_of.size == 900 and marks.tables.shape == (18 * 18, 4)
    assert marks.row_of[25 * 30 + 25] == -1 and marks.row_of[0] == -1
    assert marks.nbytes < 4 * 900 * 4
    found = find_path(grid, (2, 2), (19, 19), (1.0, 1.0), False, landmarks=marks)
    assert found.cost == pytest.approx(17 * math.sqrt(2))
    assert find_path(grid, (25, 25), (25, 25), (1.0, 1.0), False, landmarks=marks).cost == 0


def test_landmarks_spread_around_the_rim():
    labels = np.ones((50, 50), dtype=np.int32)
    chosen = choose_landmarks(labels, 8, min_region=10)
    cells = {(int(i) // 50, int(i) % 50) for i in chosen[:, 0]}
    assert len(cells) == 8
    assert {(0, 0), (0, 49), (49, 0), (49, 49)} <= cells  # the corners, and one per side
    assert all(r in (0, 49) or c in (0, 49) for r, c in cells)


def test_small_regions_get_no_landmarks():
    labels = np.zeros((10, 10), dtype=np.int32)
    labels[:3, :3] = 1
    assert choose_landmarks(labels, 4, min_region=20).shape == (4, 0)


def test_landmarks_serve_the_default_mode_despite_diagonal_gaps():
    # A diagonal NO-GO chain is open with corner cutting (where the tables are made) and
    # closed without: the bound stays admissible, the detour is found exactly.
    s = np.ones((9, 9))
    for i in range(7):  # from (0, 7) down to (6, 1); the way round is past (7, 0)
        s[i, 7 - i] = math.inf
    grid = grid_from_slowness(s)
    marks = build_landmarks(grid, (1.0, 1.0), labels_of(s), 4, min_region=1)
    for cut in (False, True):
        found = find_path(grid, (0, 0), (8, 8), (1.0, 1.0), cut, landmarks=marks)
        assert found.cost == pytest.approx(
            reference_least_cost(s, (0, 0), (8, 8), corner_cutting=cut)
        )


# -- reuse across time steps --------------------------------------------------------


def router_for(s, res, cache_bytes=1 << 24, tables=False):
    grid = grid_from_slowness(s)
    labels = {False: ndimage.label(np.isfinite(s))[0], True: labels_of(s)}
    router = Router(grid, res, labels.__getitem__, RouterConfig(cache_bytes=cache_bytes))
    if tables:
        router.landmarks = build_landmarks(grid, res, labels[True], 4, min_region=1)
    return router


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rasters(max_side=16),
    st.booleans(),
    st.booleans(),
    st.integers(0, 2**32 - 1),
    st.sampled_from([1 << 24, 2000]),
)
def test_reused_and_resumed_trees_stay_exact(case, corner_cutting, tables, seed, budget):
    s, _, dest, res = case
    router = router_for(s, res, budget, tables)
    rng = np.random.default_rng(seed)
    passable = np.argwhere(np.isfinite(s))
    # A unit stepping along its own path, then jumping elsewhere, several times.
    starts = []
    for _ in range(4):
        starts.append(tuple(passable[rng.integers(len(passable))]))
    for start in starts:
        for _step in range(3):
            expected = reference_least_cost(s, start, dest, res, corner_cutting)
            if math.isinf(expected):
                with pytest.raises(NoRoute):
                    router.path(start, dest, corner_cutting)
                break
            route = router.path(start, dest, corner_cutting)
            assert route.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
            assert_valid_path(route.cells, s, start, dest, res, corner_cutting, route.cost)
            start = tuple(route.cells[min(2, len(route.cells) - 1)])
    stats = router.cache.stats()
    assert stats["bytes"] <= budget


def test_cache_hits_on_the_path_and_resumes_off_it():
    rng = np.random.default_rng(3)
    s = 1.0 + rng.random((40, 40)) * 3
    router = router_for(s, (10.0, 10.0))
    first = router.path((0, 0), (39, 39), False)
    assert first.method == "astar" and not first.resumed
    on_path = tuple(first.cells[5])
    again = router.path(on_path, (39, 39), False)
    assert again.method == "reuse" and again.expanded == 0
    assert again.cost == pytest.approx(reference_least_cost(s, on_path, (39, 39), (10.0, 10.0)))
    far = router.path((39, 0), (39, 39), False)
    assert far.resumed
    assert far.cost == pytest.approx(reference_least_cost(s, (39, 0), (39, 39), (10.0, 10.0)))
    stats = router.cache.stats()
    assert (stats["hits"], stats["misses"], stats["resumed"]) == (1, 2, 1)
    other_mode = router.path(on_path, (39, 39), True)  # another mode is another key
    assert other_mode.method == "astar"


def test_cache_budget_evicts_least_recently_used():
    s = np.ones((10, 10))  # each tree here is some 40 cells, 700 bytes
    router = router_for(s, (1.0, 1.0), cache_bytes=3000)
    for col in range(10):
        router.path((0, 0), (9, col), False)
    stats = router.cache.stats()
    assert 0 < stats["bytes"] <= 3000 and stats["evictions"] > 0
    assert router.cache.get(((9.0, 9.0), False)) is not None  # the newest stays
    assert router.cache.get(((9.0, 0.0), False)) is None


def test_trees_too_big_for_their_share_keep_their_path():
    s = np.ones((30, 30))
    router = router_for(s, (1.0, 1.0), cache_bytes=8000)
    first = router.path((0, 0), (29, 29), False)
    tree = router.cache.get(((29.0, 29.0), False))
    assert tree is not None and not tree.resumable and tree.ids.size == len(first.cells)
    assert router.path(tuple(first.cells[3]), (29, 29), False).method == "reuse"
    off_path = router.path((29, 0), (29, 29), False)
    assert off_path.method == "astar" and not off_path.resumed
    assert off_path.cost == pytest.approx(29.0)


def test_cache_off_keeps_nothing():
    router = router_for(np.ones((5, 5)), (1.0, 1.0), cache_bytes=0)
    router.path((0, 0), (4, 4), False)
    assert router.path((0, 0), (4, 4), False).method == "astar"
    assert router.cache.stats()["entries"] == 0


# -- windowed search (rasters read window by window) --------------------------------


def reader(grid, log):
    def read(window):
        r0, r1, c0, c1 = window
        log.append(window)
        return type(grid)(np.ascontiguousarray(grid.codes[r0:r1, c0:c1]), grid.lut)

    return read


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rasters(max_side=20), st.booleans(), st.integers(1, 6))
def test_windowed_search_equals_the_reference(case, corner_cutting, first_margin):
    s, start, dest, res = case
    grid = grid_from_slowness(s)
    expected = reference_least_cost(s, start, dest, res, corner_cutting)
    windows = []
    read = reader(grid, windows)
    smin = float(grid.lut[np.isfinite(grid.lut)].min())
    if math.isinf(expected):
        with pytest.raises(NoRoute):
            windowed_path(read, s.shape, start, dest, res, corner_cutting, smin, first_margin)
        return
    found = windowed_path(read, s.shape, start, dest, res, corner_cutting, smin, first_margin)
    r0, _, c0, _ = found.window
    cells = found.cells + (r0, c0)
    assert found.cost == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert_valid_path(cells, s, start, dest, res, corner_cutting, found.cost)
    assert found.attempts == len(windows) and found.window == windows[-1]


def test_window_grows_around_a_wall_and_reads_only_what_it_needs():
    s = np.ones((200, 200))
    s[50, 20:181] = math.inf  # a wall between the endpoints, open at both ends
    grid = grid_from_slowness(s)
    windows = []
    found = windowed_path(
        reader(grid, windows), s.shape, (45, 100), (55, 100), (1.0, 1.0), False, 1.0, first_margin=4
    )
    assert found.cost == pytest.approx(reference_least_cost(s, (45, 100), (55, 100)))
    assert found.attempts > 1
    assert found.cells_read < 2 * s.size  # never the whole raster twice over


def test_window_limit_is_refused_with_its_code():
    s = np.full((100, 100), 2.0)
    grid = grid_from_slowness(s)
    with pytest.raises(RequestTooLarge, match="COSTRASTERKIT_WINDOW_MAX_CELLS"):
        windowed_path(
            reader(grid, []), s.shape, (0, 0), (99, 99), (1.0, 1.0), False, 1.0, max_cells=5000
        )


def test_window_finds_an_enclosed_destination_without_reading_the_raster():
    s = np.ones((300, 300))
    s[8:13, 8:13] = math.inf
    s[10, 10] = 1.0  # a pocket closed off by NO-GO
    grid = grid_from_slowness(s)
    windows = []
    with pytest.raises(NoRoute):
        windowed_path(reader(grid, windows), s.shape, (200, 200), (10, 10), (1.0, 1.0), False, 1.0)
    assert len(windows) == 1


def test_over_budget_trees_are_cut_to_their_paths_before_any_is_dropped():
    rng = np.random.default_rng(8)
    s = 1.0 + rng.random((40, 40)) * 3
    dests = [(39, 39 - c) for c in range(8)]
    probe = router_for(s, (1.0, 1.0))
    sizes = []
    for c, dest in enumerate(dests):
        probe.path((0, c), dest, False)
        sizes.append(probe.cache.get(((float(dest[0]), float(dest[1])), False)).nbytes)
    budget = int(0.75 * sum(sizes))
    assert max(sizes) <= budget // 4  # each fits its share whole; all eight do not
    router = router_for(s, (1.0, 1.0), cache_bytes=budget)
    firsts = [router.path((0, c), dest, False) for c, dest in enumerate(dests)]
    stats = router.cache.stats()
    assert stats["demotions"] > 0 and stats["evictions"] == 0
    assert stats["bytes"] <= budget
    oldest = router.cache.get(((39.0, 39.0), False))
    assert oldest is not None and not oldest.resumable
    on_route = tuple(firsts[0].cells[4])
    step = router.path(on_route, (39, 39), False)  # a unit walking its route
    assert step.method == "reuse"
    assert step.cost == pytest.approx(reference_least_cost(s, on_route, (39, 39)))


def test_farthest_landmarks_go_to_the_far_ends_first():
    """In an L-shaped corridor the first landmark is the end farthest from the centroid,
    the second the other end (farthest in cost from the first), then the bend region."""
    s = np.full((20, 20), np.inf)
    s[0, :] = 1.0
    s[:, 0] = 1.0
    s[0, 10:] = 5.0  # the top arm is dear: in cost its end is farthest
    marks = build_landmarks(grid_from_slowness(s), (1.0, 1.0), labels_of(s), 3, 1, threads=1)
    cells = [tuple(int(v) for v in c[0]) for c in marks.cells]
    assert {cells[0], cells[1]} == {(0, 19), (19, 0)}
    # Two at a time: the second of a pair is chosen before the first's costs are known
    # (a lower bound stands in for them): still another cell, and the same tables' kind.
    pair = build_landmarks(grid_from_slowness(s), (1.0, 1.0), labels_of(s), 3, 1, threads=2)
    cells = [tuple(int(v) for v in c[0]) for c in pair.cells]
    assert len(set(cells)) == 3 and cells[0] in {(0, 19), (19, 0)}
    with pytest.raises(ValueError, match="selection"):
        build_landmarks(grid_from_slowness(s), (1.0, 1.0), labels_of(s), 3, 1, selection="x")
