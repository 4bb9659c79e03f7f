"""Batch resistance, preprocessing state and lazily read rasters, through a real uvicorn."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from service.config import Settings
from tests.conftest import ORIGIN, Server, served_folder
from tests.raster.test_lazy import terrain, write_tiled

# Cell centres of the corridor raster (10 x 12 cells of 10 m, see conftest.corridor).
A = [ORIGIN[0] + 5, ORIGIN[1] - 55]
B = [ORIGIN[0] + 115, ORIGIN[1] - 55]
ONE = {"start": A, "destination": B, "time_step_s": 60, "max_speed_mps": 2}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    folder = served_folder(tmp_path_factory.mktemp("batch") / "rasters")
    write_tiled(folder / "tiled.tif", terrain(2))
    settings = Settings(
        rasters=folder,
        max_batch=5,
        landmark_min_cells=0,
        landmark_min_region=5,
        lazy_min_cells=5000,
    )
    with Server(settings) as server, httpx.Client(base_url=server.url, timeout=30) as client:
        yield client


def test_batch_answers_each_query_on_its_own(served):
    queries = [
        ONE,
        {**ONE, "path": "straight"},
        {**ONE, "time_step_s": -1},
        "unit",
        {**ONE, "destination": [0, 0]},
    ]
    r = served.post("/rasters/corridor/resistance/batch", json={"queries": queries})
    assert r.status_code == 200
    body = r.json()
    assert (body["raster"], body["count"], body["answered"], body["failed"]) == (
        "corridor",
        5,
        2,
        3,
    )
    results = body["results"]
    single = served.post("/rasters/corridor/resistance", json=ONE).json()
    assert results[0] == {"ok": True, **single}
    assert results[1]["ok"] and results[1]["path"] == "straight"
    assert results[2]["ok"] is False and results[2]["code"] == "validation_error"
    assert "queries[2]" in results[2]["detail"] and "time_step_s" in results[2]["detail"]
    assert results[3] == {
        "ok": False,
        "code": "validation_error",
        "detail": "queries[3] must be a JSON object, got str",
    }
    assert results[4]["code"] == "point_outside_raster"


def test_batch_limit_and_bad_bodies(served):
    r = served.post("/rasters/corridor/resistance/batch", json={"queries": [ONE] * 6})
    assert r.status_code == 413
    assert r.json()["code"] == "batch_too_large" and "limit of 5" in r.json()["detail"]
    for bad in ([ONE], {"units": [ONE]}, {"queries": ONE}, {"queries": [], "extra": 1}):
        r = served.post("/rasters/corridor/resistance/batch", json=bad)
        assert r.status_code == 422 and r.json()["code"] == "validation_error", bad
    r = served.post("/rasters/nowhere/resistance/batch", json={"queries": [ONE]})
    assert r.status_code == 404 and r.json()["code"] == "raster_not_found"
    r = served.post("/rasters/corridor/resistance/batch", json={"queries": []})
    assert r.status_code == 200 and r.json()["count"] == 0


def test_openapi_documents_the_batch(served):
    spec = served.get("/openapi.json").json()
    op = spec["paths"]["/rasters/{name}/resistance/batch"]["post"]
    assert {"200", "404", "413", "422", "503", "504"} <= set(op["responses"])
    schemas = spec["components"]["schemas"]
    queries = schemas["ResistanceBatchRequest"]["properties"]["queries"]
    # Any item is accepted (a bad one fails on its own); the description says what to send.
    assert queries["items"] == {} and "ResistanceRequest" in queries["description"]
    assert schemas["BatchError"]["required"] == ["ok", "code", "detail"]
    assert "ok" in schemas["BatchResult"]["properties"]


def test_preprocessing_becomes_ready_and_routes_stay_the_same(served):
    before = served.post("/rasters/corridor/route", json={"start": A, "destination": B}).json()
    deadline = time.monotonic() + 20
    while True:
        info = served.get("/rasters/corridor").json()
        if info["preprocessing"]["state"] == "ready" or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    prep = info["preprocessing"]
    assert prep["state"] == "ready" and prep["landmarks"] == 16
    assert prep["bytes"] == 10 * 12 * 16 * 4  # dense: most of the corridor is passable
    after = served.post("/rasters/corridor/route", json={"start": A, "destination": B}).json()
    assert after["cost_m"] == pytest.approx(before["cost_m"], rel=1e-12)
    cache = served.get("/rasters/corridor").json()["route_cache"]
    assert cache["hits"] + cache["misses"] >= 2 and cache["max_bytes"] > 0


def test_route_cache_counts_successive_time_steps(served):
    start = [ORIGIN[0] + 5, ORIGIN[1] - 5]
    before = served.get("/rasters/corridor").json()["route_cache"]
    body = {
        "start": start,
        "destination": [ORIGIN[0] + 115, ORIGIN[1] - 95],
        "time_step_s": 20,
        "max_speed_mps": 1,
    }
    for _ in range(4):  # a unit walking its route toward the same destination
        step = served.post("/rasters/corridor/resistance", json=body).json()
        assert not step["reached_destination"]
        body["start"] = step["position"]
    after = served.get("/rasters/corridor").json()["route_cache"]
    # A position on the route is answered from the tree when the tree settled its
    # entries or proves the unsettled ones dearer; otherwise the tree is resumed.
    misses = after["misses"] - before["misses"]
    assert misses <= 2 and after["hits"] - before["hits"] == 4 - misses
    assert after["resumed"] - before["resumed"] == misses - 1


def test_a_large_raster_is_served_window_by_window(served):
    info = served.get("/rasters/tiled").json()
    assert info["storage"] == "lazy" and info["memory_bytes"] == 0
    assert info["preprocessing"]["state"] == "off"
    values = terrain(2)
    free = np.argwhere(values < 90)
    (r0, c0), (r1, c1) = free[0], free[-1]
    pixel = {"start": [int(c0), int(r0)], "destination": [int(c1), int(r1)], "crs": "pixel"}
    r = served.post("/rasters/tiled/route", json=pixel)
    assert r.status_code == 200, r.text
    assert r.json()["start_cell"]["col"] == c0 and r.json()["destination_cell"]["row"] == r1
    assert served.get("/rasters/tiled").json()["windowed"]["searches"] >= 1
