"""``neighbours: 16`` on route, way points and resistance, against a real uvicorn."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ORIGIN, served_folder

from service.engine.reference import reference_least_cost16, reference_time_step16
from service.raster.files import load_raster

X0, Y0 = ORIGIN


def centre(col, row):
    return [X0 + (col + 0.5) * 10.0, Y0 - (row + 0.5) * 10.0]


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    return load_raster(served_folder(tmp_path_factory.mktemp("n16") / "r") / "corridor.tif")


@pytest.mark.parametrize("cut", [False, True])
def test_route_16_equals_reference(api, corridor, cut):
    body = {
        "start": centre(0, 0),
        "destination": centre(11, 9),
        "neighbours": 16,
        "corner_cutting": cut,
    }
    resp = api.post("/rasters/corridor/route", json=body)
    assert resp.status_code == 200, resp.text
    answer = resp.json()
    expected = reference_least_cost16(corridor.slowness, (0, 0), (9, 11), corridor.sampling, cut)
    assert answer["neighbours"] == 16
    assert answer["cost_m"] == pytest.approx(expected, rel=1e-9)
    eight = api.post("/rasters/corridor/route", json={**body, "neighbours": 8}).json()
    assert eight["neighbours"] == 8 and eight["cost_m"] > answer["cost_m"]
    steps = np.abs(np.diff(np.array(answer["path"]), axis=0)).max(axis=1)
    assert (steps == 20.0).any()  # some knight's moves were taken


def test_get_forms_and_waypoints(api):
    params = {
        "start": ",".join(map(str, centre(0, 0))),
        "destination": ",".join(map(str, centre(11, 9))),
        "neighbours": "16",
    }
    route = api.get("/rasters/corridor/route", params=params).json()
    assert route["neighbours"] == 16
    points = api.get("/rasters/corridor/waypoints", params=params).json()
    assert points["cost_m"] == route["cost_m"] and len(points["waypoints"]) >= 2
    bad = api.get("/rasters/corridor/route", params={**params, "neighbours": "12"})
    assert bad.status_code == 422 and bad.json()["code"] == "validation_error"
    assert "neighbours" in bad.json()["detail"]


def test_resistance_16_walks_knight_steps(api, corridor):
    body = {
        "start": centre(0, 0),
        "destination": centre(11, 9),
        "neighbours": 16,
        "time_step_s": 40,
        "max_speed_mps": 1.0,
    }
    answer = api.post("/rasters/corridor/resistance", json=body).json()
    cells = api.post(
        "/rasters/corridor/route",
        json={"start": body["start"], "destination": body["destination"], "neighbours": 16},
    ).json()
    path = [((Y0 - y) // 10, (x - X0) // 10) for x, y in cells["path"]]
    distance, time_used, blocked, reached = reference_time_step16(
        np.array(path, dtype=int), corridor.slowness, corridor.sampling, 1.0, 40.0
    )
    assert answer["neighbours"] == 16
    assert answer["distance_m"] == pytest.approx(distance, rel=1e-9)
    assert answer["time_s"] == pytest.approx(time_used) and answer["blocked"] is blocked
    assert math.isclose(answer["resistance"], 1 - distance / time_used / 1.0, rel_tol=1e-9)


def test_bad_neighbours_in_body(api):
    resp = api.post(
        "/rasters/corridor/route",
        json={"start": centre(0, 0), "destination": centre(3, 3), "neighbours": 4},
    )
    assert resp.status_code == 422 and resp.json()["code"] == "validation_error"
