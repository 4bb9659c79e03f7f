"""Continuous positions over HTTP: the README's worked example, and way points that begin
at the exact start and end at the exact destination without crossing NO-GO."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ORIGIN
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from service.engine.grid import grid_from_slowness
from service.engine.reference_points import cell_at, plain_segment_cost
from service.engine.router import Router, RouterConfig
from service.engine.waypoints import safe_waypoints_exact
from service.errors import NoRoute
from tests.ops.test_positions import labels, worlds

X0, Y0 = ORIGIN
# The corridor: 10 m cells of slowness 3, a corridor of slowness 1 along row 5.
P, Q = [X0 + 3, Y0 - 47], [X0 + 36, Y0 - 57]
FIRST = math.hypot(2, 8)  # P to the centre below it, 3/8 of it in the dear cell
COST = FIRST * (3 / 8 * 3 + 5 / 8 * 1) + 10 + 10 + math.hypot(11, 2)


def test_the_worked_example_route(api):
    body = api.post(
        "/rasters/corridor/route", json={"start": P, "destination": Q, "max_speed_mps": 1}
    ).json()
    assert body["cost_m"] == pytest.approx(COST, rel=1e-12)
    assert body["cost_m"] == pytest.approx(45.611209577, abs=1e-9)
    assert body["length_m"] == pytest.approx(FIRST + 20 + math.hypot(11, 2), rel=1e-12)
    want = [P, [X0 + 5, Y0 - 55], [X0 + 15, Y0 - 55], [X0 + 25, Y0 - 55], Q]
    assert np.allclose(body["path"], want, rtol=0, atol=1e-9)
    assert body["start_cell"]["row"] == 4 and body["destination_cell"]["col"] == 3


def test_the_worked_example_walk_and_a_step_from_its_position(api):
    def step(start, t):
        return api.post(
            "/rasters/corridor/resistance",
            json={"start": start, "destination": Q, "time_step_s": t, "max_speed_mps": 1},
        ).json()

    ten = step(P, 10)  # 3.092 m in 9.276 s in the dear cell, then 0.724 s in the corridor
    assert ten["distance_m"] == pytest.approx(FIRST * 3 / 8 + (10 - FIRST * 3 / 8 * 3), abs=1e-9)
    x, y = ten["position"]
    assert math.hypot(x - P[0], y - P[1]) == pytest.approx(ten["distance_m"], abs=1e-9)
    # From there a re-plan cuts the corner into the corridor: never dearer than going on.
    rest = api.post(
        "/rasters/corridor/route", json={"start": ten["position"], "destination": Q}
    ).json()
    assert rest["cost_m"] <= COST - 10 + 1e-9
    # On the corridor the route from the position is the same one: steps add up.
    twenty, thirty = step(P, 20), step(P, 30)
    again = step(twenty["position"], 10)
    assert twenty["distance_m"] + again["distance_m"] == pytest.approx(
        thirty["distance_m"], rel=1e-9
    )
    assert again["position"] == pytest.approx(thirty["position"], abs=1e-6)
    # Past the first piece the unit stands on a centre-to-centre segment: it joins the
    # graph there, and the route from it is the rest of the same route, to the cost.
    # (After 25 s it is in column 1, two cells from Q's: no straight way to Q from there.)
    on = step(P, 25)["position"]
    assert on[1] == pytest.approx(Y0 - 55, abs=1e-9)
    rest = api.post("/rasters/corridor/route", json={"start": on, "destination": Q}).json()
    assert rest["cost_m"] == pytest.approx(COST - 25, rel=1e-9)
    assert np.allclose(rest["path"][1:], [[X0 + 25, Y0 - 55], Q], rtol=0, atol=1e-9)
    whole = step(P, 1000)
    assert whole["reached_destination"] and whole["position"] == pytest.approx(Q, abs=1e-9)
    assert whole["time_s"] == pytest.approx(COST, rel=1e-12)


def test_way_points_begin_and_end_at_the_points(api):
    body = api.post(
        "/rasters/corridor/waypoints", json={"start": P, "destination": Q, "epsilon_m": 1}
    ).json()
    assert body["waypoints"][0] == pytest.approx(P) and body["waypoints"][-1] == pytest.approx(Q)
    # Across the wall: through its gap, no leg crossing NO-GO.
    far = [X0 + 113, Y0 - 12]
    body = api.post(
        "/rasters/corridor/waypoints", json={"start": P, "destination": far, "epsilon_m": 50}
    ).json()
    assert body["waypoints"][0] == pytest.approx(P) and body["waypoints"][-1] == pytest.approx(far)
    assert len(body["waypoints"]) >= 3  # the straight line would cross the wall


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.data(), st.booleans(), st.sampled_from([0.5, 5.0, 50.0]))
def test_no_way_point_leg_crosses_no_go(world, data, cut, epsilon):
    """(7): way points begin at P, end at Q, and each leg is a passable segment."""
    s, sampling = world
    rows, cols = s.shape
    p = (data.draw(st.floats(-0.5, rows - 0.51)), data.draw(st.floats(-0.5, cols - 0.51)))
    q = (data.draw(st.floats(-0.5, rows - 0.51)), data.draw(st.floats(-0.5, cols - 0.51)))
    assume(math.isfinite(s[cell_at(*p, s.shape)]) and math.isfinite(s[cell_at(*q, s.shape)]))
    grid = grid_from_slowness(s)
    router = Router(grid, sampling, labels(s), RouterConfig(landmarks=0))
    try:
        line = router.path(p, q, cut).polyline
    except NoRoute:
        return
    xy = np.column_stack((line[:, 1] * sampling[1], -line[:, 0] * sampling[0]))
    keep = safe_waypoints_exact(line, xy, epsilon, grid.codes, grid.lut, cut)
    points = line[keep]
    assert tuple(points[0]) == p and tuple(points[-1]) == q
    for a, b in zip(points[:-1], points[1:]):
        assert plain_segment_cost(tuple(a), tuple(b), s, sampling, cut) < math.inf


def test_alternatives_start_and_end_at_the_points(tmp_path):
    from calls import route
    from conftest import write_raster

    from service.raster.files import load_raster

    rng = np.random.default_rng(4)
    values = rng.integers(0, 70, (30, 30)).astype(np.uint8)
    raster = load_raster(write_raster(tmp_path / "alt.tif", values))
    p, q = [X0 + 13.7, Y0 - 21.2], [X0 + 271.1, Y0 - 288.4]
    out = route(raster, p, q, alternatives=3, max_stretch=1.5, max_shared=0.8)
    best = route(raster, p, q)
    assert out["cost_m"] == pytest.approx(best["cost_m"], rel=1e-12)
    assert len(out["alternatives"]) >= 2
    assert out["alternatives"][0]["cost_m"] == pytest.approx(best["cost_m"], rel=1e-12)
    for alt in out["alternatives"]:
        assert alt["path"][0] == pytest.approx(p) and alt["path"][-1] == pytest.approx(q)
        assert alt["cost_m"] >= best["cost_m"] * (1 - 1e-12)
