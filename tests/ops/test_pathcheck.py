"""Path check on hand-made rasters: passability, first NO-GO point, straight time, detours."""

from __future__ import annotations

import numpy as np
import pytest
from calls import path_check, route
from conftest import ORIGIN, write_raster

from service.engine.line import straight_line_cells
from service.engine.reference import reference_least_cost
from service.raster.files import load_raster

X0, Y0 = ORIGIN


def centre(row, col):
    return (X0 + (col + 0.5) * 10.0, Y0 - (row + 0.5) * 10.0)


@pytest.fixture(scope="module")
def rasters(tmp_path_factory):
    folder = tmp_path_factory.mktemp("check")
    wall = np.zeros((8, 10), dtype=np.uint8)
    wall[:7, 5] = 90  # a wall with a gap in the bottom row
    half = np.full((8, 10), 45, dtype=np.uint8)  # r = 0.5 everywhere
    chain = np.zeros((6, 6), dtype=np.uint8)
    for i in range(6):
        chain[i, 5 - i] = 90  # passable only by corner cutting
    return {
        name: load_raster(write_raster(folder / f"{name}.tif", a))
        for name, a in (("wall", wall), ("half", half), ("chain", chain))
    }


def test_open_leg_time_and_blocked_leg_with_detour(rasters):
    raster = rasters["wall"]
    out = path_check(
        raster, [centre(2, 0), centre(2, 9), centre(7, 9), centre(7, 0)], max_speed_mps=2.0
    )
    blocked, down, along = out["legs"]
    assert not blocked["passable"] and blocked["straight_time_s"] is None
    hit = blocked["first_no_go"]
    assert (hit["cell"]["col"], hit["cell"]["row"], hit["reason"]) == (5, 2, "no_go_cell")
    # 1 mm short of the wall cell's edge, as a time step stops a unit
    assert hit["point"] == pytest.approx([X0 + 50.0 - 0.001, centre(2, 0)[1]], abs=1e-9)
    assert hit["distance_m"] == pytest.approx(45.0 - 0.001)
    detour = blocked["detour"]
    slowness = raster.grid.slowness()
    want = reference_least_cost(slowness, (2, 0), (2, 9), (10.0, 10.0))
    assert detour["cost_m"] == pytest.approx(want)
    assert detour["travel_time_s"] == pytest.approx(detour["cost_m"] / 2.0)
    assert detour["waypoints"][0] == list(centre(2, 0))
    assert detour["waypoints"][-1] == list(centre(2, 9))
    for a, b in zip(detour["waypoints"], detour["waypoints"][1:]):  # no leg crosses NO-GO
        cells = straight_line_cells(cell_of(a), cell_of(b))
        assert not raster.no_go[cells[:, 0], cells[:, 1]].any()
    assert (down["passable"], along["passable"]) == (True, True)
    assert down["straight_time_s"] == pytest.approx(50.0 / 2.0)
    assert along["straight_time_s"] == pytest.approx(90.0 / 2.0)
    assert (out["all_passable"], out["blocked_legs"], out["leg_count"]) == (False, [0], 3)
    assert out["straight_time_s"] == pytest.approx(70.0)
    assert out["total_time_s"] == pytest.approx(70.0 + detour["travel_time_s"])


def cell_of(xy):
    return (int((Y0 - xy[1]) // 10), int((xy[0] - X0) // 10))


def test_straight_time_is_the_walk_time_of_the_straight_segment(rasters):
    """From the exact way point to the next: the straight segment itself, not a chain of
    cells (with slope distance, whose routes join centres, the chain of cells)."""
    start, end = centre(0, 0), (X0 + 73.0, Y0 - 38.0)
    out = path_check(rasters["half"], [start, end], max_speed_mps=1.0)
    length = np.hypot(end[0] - start[0], end[1] - start[1])
    leg = out["legs"][0]
    assert out["all_passable"] and leg["first_no_go"] is None
    assert leg["straight_length_m"] == pytest.approx(length, rel=1e-12)
    assert out["straight_time_s"] == pytest.approx(length * 2.0, rel=1e-12)  # half speed
    assert out["total_time_s"] == out["straight_time_s"]


@pytest.mark.parametrize("cut, passable", [(False, False), (True, True)])
def test_diagonal_squeeze_blocks_unless_corner_cutting(rasters, cut, passable):
    out = path_check(
        rasters["chain"], [centre(0, 0), centre(5, 5)], max_speed_mps=1.0, corner_cutting=cut
    )
    leg = out["legs"][0]
    assert leg["passable"] is passable
    if not passable:
        assert leg["first_no_go"]["reason"] == "diagonal_squeeze"
        assert leg["detour"] is None and leg["detour_error"]["code"] == "no_route"
        assert out["total_time_s"] is None


def test_a_way_point_on_no_go_has_no_detour(rasters):
    out = path_check(rasters["wall"], [centre(0, 0), centre(0, 5)], max_speed_mps=1.0)
    leg = out["legs"][0]
    assert not leg["passable"] and leg["first_no_go"]["cell"]["col"] == 5
    assert leg["detour_error"]["code"] == "endpoint_no_go"


def test_geojson_has_a_feature_per_leg_and_detour(rasters):
    out = path_check(
        rasters["wall"], [centre(2, 0), centre(2, 9), centre(7, 9)], max_speed_mps=1.0, geojson=True
    )
    assert out["type"] == "FeatureCollection"
    roles = [(f["properties"]["role"], f["properties"]["leg"]) for f in out["features"]]
    assert roles == [("leg", 0), ("detour", 0), ("leg", 1)]
    assert out["properties"]["blocked_legs"] == [0]
    assert out["features"][0]["properties"]["detour"]["cost_m"] > 0


def test_a_blocked_leg_between_exact_points_detours_from_and_to_them(rasters):
    """Way points off the centres: the detour begins and ends at them, costs what the
    exact route between them costs, and none of its straight legs crosses NO-GO."""
    from service.engine.segments import segment_cost

    raster = rasters["wall"]
    start, end = (X0 + 13.0, Y0 - 21.0), (X0 + 88.0, Y0 - 27.5)
    out = path_check(raster, [start, end], max_speed_mps=1.0)
    leg = out["legs"][0]
    assert not leg["passable"] and leg["first_no_go"]["cell"]["col"] == 5
    x, _ = leg["first_no_go"]["point"]
    assert X0 + 50.0 - 0.001 <= x < X0 + 50.0  # 1 mm short along the slanted leg
    detour = leg["detour"]
    want = route(raster, list(start), list(end))
    assert detour["cost_m"] == pytest.approx(want["cost_m"], rel=1e-12)
    assert detour["waypoints"][0] == pytest.approx(list(start), abs=1e-9)
    assert detour["waypoints"][-1] == pytest.approx(list(end), abs=1e-9)
    grid = raster.grid
    for a, b in zip(detour["waypoints"], detour["waypoints"][1:]):
        pa, pb = (Y0 - a[1]) / 10 - 0.5, (a[0] - X0) / 10 - 0.5
        qa, qb = (Y0 - b[1]) / 10 - 0.5, (b[0] - X0) / 10 - 0.5
        cost = segment_cost(pa, pb, qa, qb, grid.codes, grid.lut, 10.0, 10.0, False)
        assert np.isfinite(cost)
