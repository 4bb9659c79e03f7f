"""Objectives are exact: random rasters, layers, observers and weights; the optimum held to
the plain reference Dijkstra on ``slowness * (time + sum w * values)`` made by plain loops,
and every reported term to the plain cost of the returned path on ``slowness * values``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from affine import Affine
from calls import Objective, Observer, concealed_route, route
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from rasterio.crs import CRS

from service.engine.reference import (
    reference_objective_slowness,
)
from service.engine.reference_points import plain_segment_cost, reference_point_route
from service.engine.reference_slope import plain_piece, reference_slope_route
from service.engine.viewshed import add_viewshed
from service.errors import (
    InvalidObjective,
    NoLayers,
    NoRoute,
    UnknownLayer,
    UnsupportedCombination,
)
from service.ops.options import Exposure
from service.raster.memory import CostRaster
from service.raster.stacklayers import StackLayers

MAX_COST = 90
RES = 10.0
SAMPLING = (RES, RES)
CLASSES = {"road": 0, "water": 1}


def make(values, forest_pct, features, slope, elevation) -> CostRaster:
    layers = StackLayers("t.layers", forest_pct, slope, features, dict(CLASSES))
    return CostRaster(
        "t",
        values,
        Affine(RES, 0, 0, 0, -RES, 0),
        CRS.from_epsg(3006),
        MAX_COST,
        elevation=elevation,
        layers=layers,
    )


def layer_values(raster: CostRaster, name: str) -> np.ndarray:
    """The layer as the model defines it, by plain loops over the stored arrays."""
    stack = raster.layers
    rows, cols = raster.shape
    out = np.zeros((rows, cols))
    for r in range(rows):
        for c in range(cols):
            if name == "forest":
                out[r, c] = int(stack.forest_pct[r, c]) / 100.0
            elif name == "slope":
                out[r, c] = float(stack.slope_deg[r, c])
            else:
                out[r, c] = float((int(stack.features[r, c]) >> CLASSES[name]) & 1)
    return out


def seen_by(raster: CostRaster, observer: Observer) -> np.ndarray:
    visible = np.zeros(raster.shape, dtype=bool)
    col, row = int(observer.point[0] // RES), int(-observer.point[1] // RES)
    add_viewshed(
        visible,
        raster.elevation,
        (row, col),
        SAMPLING,
        observer.eye_height_m,
        observer.target_height_m,
        observer.range_m,
    )
    return visible


def to_centres(path) -> list[tuple[float, float]]:
    """Map coordinates -> centre coordinates ``(row, col)`` of this test's transform."""
    return [(-y / RES - 0.5, x / RES - 0.5) for x, y in path]


def to_cells(path) -> list[tuple[int, int]]:
    return [(int(-y // RES), int(x // RES)) for x, y in path]


@st.composite
def cases(draw):
    rows, cols = draw(st.integers(3, 8)), draw(st.integers(3, 8))
    n = rows * cols

    def grid(choices, dtype):
        cells = draw(st.lists(st.sampled_from(choices), min_size=n, max_size=n))
        return np.array(cells, dtype=dtype).reshape(rows, cols)

    values = grid([0, 10, 30, 60, 89, 90], np.uint8)
    forest = grid([0, 20, 50, 100], np.uint8)
    features = grid([0, 1, 2, 3], np.uint32)
    slope = grid([0.0, 2.5, 10.0, 31.25], np.float32)
    elevation = grid([0.0, 1.0, 4.0, 9.0], np.float32)
    weights = st.floats(-1.5, 3.0, allow_nan=False).map(lambda w: round(w, 3))
    names = draw(st.lists(st.sampled_from(["forest", "slope", "road", "water"]), unique=True))
    layers = tuple((name, draw(weights) / (20.0 if name == "slope" else 1.0)) for name in names)
    exposure = None
    if draw(st.booleans()):
        obs = Observer(
            (draw(st.floats(0.5, cols * RES - 0.5)), -draw(st.floats(0.5, rows * RES - 0.5))),
            eye_height_m=draw(st.sampled_from([0.0, 2.0, 10.0])),
            range_m=draw(st.sampled_from([25.0, 60.0, 1000.0])),
        )
        exposure = Exposure((obs,), draw(weights))
    time = draw(st.sampled_from([1.0, 0.5, 2.0, 0.0]))
    objective = Objective(time, exposure, layers)
    # Anywhere in a cell, its edges and corners included (a point there belongs to the
    # cell east/south of it, floor rule, in the reference as in the service).
    inside = st.one_of(st.sampled_from([0.0, 0.5]), st.floats(0.0, 0.99))
    point = st.builds(
        lambda c, fc, r, fr: ((c + fc) * RES, -(r + fr) * RES),
        st.integers(0, cols - 1),
        inside,
        st.integers(0, rows - 1),
        inside,
    )
    graph = {
        "neighbours": draw(st.sampled_from([8, 16])),
        "slope_distance": draw(st.booleans()),
        "corner_cutting": draw(st.booleans()),
    }
    return (values, forest, features, slope, elevation), objective, draw(point), draw(point), graph


def terms_of(raster: CostRaster, objective: Objective):
    """``(name, weight, values)`` of each term but time, by the model's definitions."""
    out = []
    if objective.exposure is not None:
        seen = seen_by(raster, objective.exposure.observers[0]).astype(np.float64)
        out.append(("exposure", objective.exposure.weight, seen))
    for name, weight in objective.layers:
        out.append((name, weight, layer_values(raster, name)))
    return out


def path_cost_on(slowness, answer, graph) -> float:
    """The plain cost of the answer's path on ``slowness``: its exact polyline for the
    planar graphs, over the ground (by quadrature) with slope distance."""
    pts = to_centres(answer["path"])
    if graph["slope_distance"]:
        z, n = graph["heights"], graph["neighbours"]
        return sum(plain_piece(p, q, slowness, z, SAMPLING, n) for p, q in zip(pts, pts[1:]))
    cc = graph["corner_cutting"]
    return sum(plain_segment_cost(p, q, slowness, SAMPLING, cc) for p, q in zip(pts, pts[1:]))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_objective_optimum_and_terms_match_the_reference(case):
    arrays, objective, p, q, graph = case
    raster = make(*arrays)
    slowness = raster.slowness
    start, dest = to_cells([p])[0], to_cells([q])[0]
    assume(math.isfinite(slowness[start]) and math.isfinite(slowness[dest]))
    terms = terms_of(raster, objective)
    combined = reference_objective_slowness(slowness, objective.time, [t[1:] for t in terms])
    multiplier = np.full(raster.shape, objective.time)
    for _, weight, values in terms:
        multiplier = multiplier + weight * values
    labels = raster.components(graph["corner_cutting"])
    reach = (labels == labels[start]) & np.isfinite(slowness)
    heights = raster.elevation if graph["slope_distance"] else None
    kw = {**graph, "objective": objective, "max_speed_mps": 2.0}
    if (reach & (multiplier <= 0)).any():
        event("refused: a reachable cell costs 0 or less")
        with pytest.raises(InvalidObjective) as info:
            route(raster, p, q, **kw)
        named = "cell [col" if terms else "time weight"
        assert info.value.code == "invalid_objective" and named in info.value.detail
        return
    pc, qc = (-p[1] / RES - 0.5, p[0] / RES - 0.5), (-q[1] / RES - 0.5, q[0] / RES - 0.5)
    cc, n = graph["corner_cutting"], graph["neighbours"]
    if graph["slope_distance"]:
        expected = reference_slope_route(combined, heights, pc, qc, SAMPLING, cc, n)
    else:
        expected = reference_point_route(combined, pc, qc, SAMPLING, cc, n)
    if math.isinf(expected):
        event("no route")
        with pytest.raises(NoRoute):
            route(raster, p, q, **kw)
        return
    event(f"compared: {len(terms)} terms besides time")
    answer = route(raster, p, q, **kw)
    block = answer["objective"]
    assert block["cost_m"] == pytest.approx(expected, rel=1e-9, abs=1e-9)
    measure = {**graph, "heights": heights}
    # The time term is the answer's cost_m: the path's cost on the real raster.
    time_cost = path_cost_on(slowness, answer, measure)
    assert block["time_cost_m"] == answer["cost_m"]
    assert block["time_cost_m"] == pytest.approx(time_cost, rel=1e-9, abs=1e-9)
    assert block["time_s"] == pytest.approx(time_cost / 2.0, rel=1e-9, abs=1e-9)
    total, scale = objective.time * block["time_cost_m"], abs(objective.time * time_cost)
    for name, weight, values in terms:
        valued = reference_objective_slowness(slowness, 0.0, [(1.0, values)])
        want = path_cost_on(valued, answer, measure)
        got = block["exposed_cost_m"] if name == "exposure" else block["layer_cost_m"][name]
        assert got == pytest.approx(want, rel=1e-9, abs=1e-9), name
        total += weight * got
        scale += abs(weight * got)
    # The searched optimum is the sum of the weighted terms along the path found.
    assert block["cost_m"] == pytest.approx(total, abs=1e-9 * max(scale, 1.0))
    assert (block["time"], block["layer"]) == (objective.time, dict(objective.layers))


def small_raster() -> CostRaster:
    values = np.full((4, 5), 30, dtype=np.uint8)
    values[:, 2] = 90
    values[3, 2] = 0
    forest = np.zeros((4, 5), dtype=np.uint8)
    forest[0, :2] = 100
    return make(values, forest, np.zeros((4, 5), np.uint32), None, None)


def test_unknown_layer_names_it_and_lists_the_known():
    with pytest.raises(UnknownLayer) as info:
        route(small_raster(), (5, -5), (45, -5), objective=Objective(layers=(("forst", 1.0),)))
    detail = info.value.detail
    assert "'forst'" in detail and "forest" in detail and "road" in detail
    assert info.value.code == "unknown_layer"


def test_layers_on_a_raster_without_a_stack_are_refused():
    bare = CostRaster(
        "bare", np.zeros((3, 3), np.uint8), Affine(RES, 0, 0, 0, -RES, 0), CRS.from_epsg(3006), 90
    )
    with pytest.raises(NoLayers) as info:
        route(bare, (5, -5), (25, -25), objective=Objective(layers=(("forest", -0.3),)))
    assert "no layer stack" in info.value.detail and info.value.code == "no_layers"
    # time alone needs no layers, and equals the plain route scaled
    plain = route(bare, (5, -5), (25, -25))
    timed = route(bare, (5, -5), (25, -25), objective=Objective(time=3.0))
    assert timed["objective"]["cost_m"] == pytest.approx(3 * plain["cost_m"], rel=1e-12)
    assert plain["objective"] is None


def test_weights_that_make_a_reachable_cell_free_are_refused_naming_it():
    raster = small_raster()
    with pytest.raises(InvalidObjective) as info:
        route(raster, (5, -35), (45, -35), objective=Objective(layers=(("forest", -1.0),)))
    detail = info.value.detail
    assert "cell [col 0, row 0]" in detail and "layer forest" in detail and "-1" in detail
    # -0.99 keeps every cell above 0: answered
    ok = route(raster, (5, -35), (45, -35), objective=Objective(layers=(("forest", -0.99),)))
    assert ok["objective"]["layer"] == {"forest": -0.99}
    with pytest.raises(InvalidObjective, match="time"):
        route(raster, (5, -35), (45, -35), objective=Objective(time=0.0))


def test_a_free_cell_the_route_cannot_reach_does_not_count():
    values = np.full((3, 5), 30, dtype=np.uint8)
    values[:, 2] = 90  # a full wall: the west never reaches the east
    forest = np.zeros((3, 5), dtype=np.uint8)
    forest[:, 4] = 100
    raster = make(values, forest, np.zeros((3, 5), np.uint32), None, None)
    answer = route(raster, (5, -5), (15, -25), objective=Objective(layers=(("forest", -2.0),)))
    assert answer["objective"]["layer_cost_m"] == {"forest": 0.0}


def test_exposure_needs_elevation():
    from service.errors import NoElevation

    obs = Exposure((Observer((5.0, -5.0)),), 2.0)
    with pytest.raises(NoElevation):
        route(small_raster(), (5, -35), (45, -35), objective=Objective(exposure=obs))


def test_straight_resistance_refuses_an_objective():
    from calls import resistance

    with pytest.raises(UnsupportedCombination, match="straight"):
        resistance(
            small_raster(),
            (5, -35),
            (45, -35),
            time_step_s=10,
            max_speed_mps=1,
            path="straight",
            objective=Objective(layers=(("forest", 1.0),)),
        )


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(cases())
def test_concealed_is_the_objective_of_time_and_exposure(case):
    arrays, objective, p, q, graph = case
    raster = make(*arrays)
    assume(objective.exposure is not None)
    slowness = raster.slowness
    start, dest = to_cells([p])[0], to_cells([q])[0]
    assume(math.isfinite(slowness[start]) and math.isfinite(slowness[dest]))
    observers, weight = objective.exposure.observers, abs(objective.exposure.weight)
    try:
        concealed = concealed_route(raster, p, q, observers, weight, max_speed_mps=2.0, **graph)
    except NoRoute:
        return
    as_objective = Objective(1.0, Exposure(observers, weight))
    answer = route(raster, p, q, objective=as_objective, max_speed_mps=2.0, **graph)
    assert answer["path"] == concealed["path"]
    assert answer["cost_m"] == concealed["cost_m"]
    block = answer["objective"]
    assert block["cost_m"] == concealed["weighted_cost_m"]
    assert block["exposed_cost_m"] == pytest.approx(concealed["exposed_cost_m"], rel=1e-9, abs=1e-9)


def test_a_raster_read_window_by_window_takes_time_alone(make_raster):
    from service.engine.router import RouterConfig
    from service.errors import NoElevation
    from service.raster.files import open_raster

    values = np.full((6, 6), 20, dtype=np.uint8)
    path = make_raster("lazy", values)
    lazy = open_raster(path, 90, 1, RouterConfig(), None)
    assert lazy.storage == "lazy"
    x0, y0 = 600_000.0, 6_700_000.0
    a, b = (x0 + 5, y0 - 5), (x0 + 55, y0 - 45)
    plain = route(lazy, a, b)
    timed = route(lazy, a, b, objective=Objective(time=2.0))
    assert timed["objective"]["cost_m"] == pytest.approx(2 * plain["cost_m"], rel=1e-12)
    with pytest.raises(NoLayers):
        route(lazy, a, b, objective=Objective(layers=(("forest", 1.0),)))
    with pytest.raises(NoElevation):
        route(lazy, a, b, objective=Objective(exposure=Exposure((Observer(a),), 1.0)))


def test_an_objective_is_prepared_once_per_raster_and_its_trees_are_reused():
    """A unit stepping with an objective: the weighted grid is made once (kept in
    ``raster.derived``), the second route is read off the first one's tree, equal to a
    fresh search on the same grid; another objective, or another raster, is apart."""
    values = np.full((30, 40), 30, dtype=np.uint8)
    values[5:25, 20] = 90
    forest = np.zeros((30, 40), dtype=np.uint8)
    forest[:15, :] = 100
    raster = make(values, forest, np.zeros((30, 40), np.uint32), None, None)
    seek = Objective(layers=(("forest", -0.5),))
    first = route(raster, (15, -155), (385, -145), objective=seek)
    again = route(raster, (25, -155), (385, -145), objective=seek)
    assert raster.derived.misses == 1 and raster.derived.hits == 1 and len(raster.derived) == 1
    fresh = make(values, forest, np.zeros((30, 40), np.uint32), None, None)
    want = route(fresh, (25, -155), (385, -145), objective=seek)
    for key in ("cost_m", "time_cost_m"):
        assert again["objective"][key] == pytest.approx(want["objective"][key], rel=1e-12)
    forest_cost = again["objective"]["layer_cost_m"]["forest"]
    assert forest_cost == pytest.approx(want["objective"]["layer_cost_m"]["forest"], rel=1e-12)
    # (the path itself may be another of the same cost: ties fall differently in a tree)
    assert again["path"][0] == [25, -155] and again["path"][-1] == [385, -145]
    assert first["objective"]["layer_cost_m"]["forest"] > 0  # it went through the forest
    shun = route(raster, (25, -155), (385, -145), objective=Objective(layers=(("forest", 0.5),)))
    assert len(raster.derived) == 2 and shun["objective"]["cost_m"] > again["objective"]["cost_m"]


def test_a_prepared_objective_still_refuses_per_region():
    """The cells an objective makes free are found once; each request is refused only
    when its start's region holds one."""
    values = np.full((3, 5), 30, dtype=np.uint8)
    values[:, 2] = 90  # a full wall
    forest = np.zeros((3, 5), dtype=np.uint8)
    forest[:, 4] = 100  # free under forest -1, east of the wall only
    raster = make(values, forest, np.zeros((3, 5), np.uint32), None, None)
    bad = Objective(layers=(("forest", -1.0),))
    west = route(raster, (5, -5), (15, -25), objective=bad)
    assert west["objective"]["layer_cost_m"] == {"forest": 0.0}
    for _ in range(2):
        with pytest.raises(InvalidObjective, match=r"cell \[col 4, row 0\]"):
            route(raster, (35, -5), (45, -25), objective=bad)
    assert raster.derived.misses == 1
