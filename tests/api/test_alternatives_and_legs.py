"""Alternatives, multi-leg resistance and path check through a real uvicorn."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from conftest import ORIGIN, Server, served_folder, write_raster

from service.config import Settings
from service.engine.reference import reference_least_cost
from service.raster.files import load_raster

X0, Y0 = ORIGIN


def ring() -> np.ndarray:
    """A 3-cell-wide ring round a NO-GO block: a cheap lower lane and a dearer upper one."""
    rng = np.random.default_rng(3)
    a = np.full((20, 40), 90, dtype=np.uint8)
    a[2:18, 2:38] = 0
    a[5:15, 5:35] = 90
    a[2:5, 5:35] = rng.integers(20, 40, (3, 30))
    a[15:18, 5:35] = rng.integers(0, 20, (3, 30))
    return a


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    folder = served_folder(tmp_path_factory.mktemp("issue7") / "rasters")
    path = write_raster(folder / "ring.tif", ring())
    with (
        Server(Settings(rasters=folder)) as server,
        httpx.Client(base_url=server.url, timeout=30) as client,
    ):
        yield client, load_raster(path)


def centre(row, col):
    return [X0 + (col + 0.5) * 10.0, Y0 - (row + 0.5) * 10.0]


def ok(resp):
    assert resp.status_code == 200, resp.text
    return resp.json()


def refused(resp, status, code, *words):
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"detail", "code"} and body["code"] == code, body
    for word in words:
        assert word in body["detail"], body


RING = {"start": centre(10, 3), "destination": centre(10, 36)}


def forced(raster, lane):
    s = raster.grid.slowness()
    s[(slice(2, 5) if lane == "lower" else slice(15, 18)), 5:35] = np.inf
    return reference_least_cost(s, (10, 3), (10, 36), (10.0, 10.0))


def test_route_alternatives_through_both_lanes(served):
    api, raster = served
    single = ok(api.post("/rasters/ring/route", json={**RING, "max_speed_mps": 2}))
    body = {**RING, "max_speed_mps": 2, "alternatives": 3, "max_stretch": 3.0}
    many = ok(api.post("/rasters/ring/route", json=body))
    assert {k: many[k] for k in single} == single  # the main fields are unchanged
    costs = [a["cost_m"] for a in many["alternatives"]]
    assert costs == pytest.approx([forced(raster, "lower"), forced(raster, "upper")], rel=1e-9)
    assert many["alternatives"][0]["path"] == single["path"]
    assert many["alternatives"][1]["travel_time_s"] == pytest.approx(costs[1] / 2)
    assert many["alternatives"][1]["shared_share"] <= 0.5
    assert many["alternatives_note"].startswith("only 2 of 3 routes")
    got = ok(
        api.get(
            "/rasters/ring/route",
            params={
                "start": "600035,6699895",
                "destination": "600365,6699895",
                "max_speed_mps": 2,
                "alternatives": 3,
                "max_stretch": 3,
            },
        )
    )
    assert got == many


def test_alternatives_in_geojson_and_way_points(served):
    api, _ = served
    body = {**RING, "alternatives": 2, "max_stretch": 3.0}
    fc = ok(api.post("/rasters/ring/route", json={**body, "format": "geojson"}))
    assert fc["type"] == "FeatureCollection"
    assert [f["properties"]["rank"] for f in fc["features"]] == [0, 1]
    assert fc["properties"]["alternatives_note"] is None
    wp = ok(api.post("/rasters/ring/waypoints", json=body))
    assert len(wp["alternatives"]) == 2 and wp["waypoints"] == wp["alternatives"][0]["waypoints"]
    assert all(len(a["waypoints"]) >= 2 for a in wp["alternatives"])


@pytest.mark.parametrize(
    "extra, code, words",
    [
        ({"alternatives": 6}, "validation_error", ["alternatives"]),
        ({"alternatives": 0}, "validation_error", ["alternatives"]),
        ({"max_stretch": 0.9}, "validation_error", ["max_stretch"]),
        ({"max_shared": 1.5}, "validation_error", ["max_shared"]),
        ({"alternatives": 2, "format": "png"}, "unsupported_combination", ["png"]),
    ],
)
def test_bad_alternatives_are_refused(served, extra, code, words):
    refused(served[0].post("/rasters/ring/route", json={**RING, **extra}), 422, code, *words)


STEP = {
    "start": centre(10, 3),
    "destination": centre(2, 3),
    "then": [centre(2, 36)],
    "time_step_s": 60,
    "max_speed_mps": 2,
}


def test_resistance_with_then_in_post_get_and_batch(served):
    api, _ = served
    one = ok(api.post("/rasters/ring/resistance", json=STEP))
    assert (one["waypoints_passed"], one["waypoints_total"]) == (1, 2)
    assert one["distance_m"] > 80.0 and not one["reached_destination"]
    got = ok(
        api.get(
            "/rasters/ring/resistance",
            params={
                "start": "600035,6699895",
                "destination": "600035,6699975",
                "then": "600365,6699975",
                "time_step_s": 60,
                "max_speed_mps": 2,
            },
        )
    )
    assert got == one
    batch = ok(api.post("/rasters/ring/resistance/batch", json={"queries": [STEP]}))
    assert batch["results"][0] == {"ok": True, **one}


def test_resistance_then_errors(served):
    api, _ = served
    refused(
        api.post("/rasters/ring/resistance", json={**STEP, "then": [[0, 0]]}),
        422,
        "point_outside_raster",
        "then[0]",
    )
    refused(
        api.post("/rasters/ring/resistance", json={**STEP, "then": [[1, "x"]]}),
        422,
        "validation_error",
        "then",
    )


CHECK = {"waypoints": [centre(10, 3), centre(10, 36), centre(16, 36)], "max_speed_mps": 2}


def test_path_check_json_get_and_geojson(served):
    api, raster = served
    out = ok(api.post("/rasters/ring/path/check", json=CHECK))
    assert (out["all_passable"], out["blocked_legs"]) == (False, [0])
    assert out["legs"][0]["first_no_go"]["cell"]["col"] == 5
    assert out["legs"][0]["detour"]["cost_m"] == pytest.approx(forced(raster, "lower"))
    assert out["legs"][1]["passable"]
    got = ok(
        api.get(
            "/rasters/ring/path/check",
            params={
                "waypoints": "600035,6699895;600365,6699895;600365,6699835",
                "max_speed_mps": 2,
            },
        )
    )
    assert got == out
    fc = ok(api.post("/rasters/ring/path/check", json={**CHECK, "format": "geojson"}))
    assert [f["properties"]["role"] for f in fc["features"]] == ["leg", "detour", "leg"]
    assert fc["properties"]["total_time_s"] == pytest.approx(out["total_time_s"])


def test_path_check_errors(served):
    api, _ = served
    refused(
        api.post("/rasters/ring/path/check", json={**CHECK, "waypoints": [centre(1, 1)]}),
        422,
        "validation_error",
        "waypoints",
    )
    refused(
        api.post("/rasters/ring/path/check", json={**CHECK, "waypoints": [centre(1, 1), [0, 0]]}),
        422,
        "point_outside_raster",
        "waypoints[1]",
    )
    refused(api.post("/rasters/nope/path/check", json=CHECK), 404, "raster_not_found")
    refused(
        api.get("/rasters/ring/path/check", params={"waypoints": "1,2", "bogus": 1}),
        422,
        "validation_error",
        "bogus",
    )


def test_a_raster_read_window_by_window_answers_the_same(served, tmp_path):
    from tests.raster.test_lazy import write_tiled

    api, _ = served
    folder = tmp_path / "rasters"
    folder.mkdir()
    write_tiled(folder / "ring.tif", ring(), tile=16, overviews=False)
    with (
        Server(Settings(rasters=folder, lazy_min_cells=500)) as server,
        httpx.Client(base_url=server.url, timeout=30) as lazy,
    ):
        assert ok(lazy.get("/rasters/ring"))["storage"] == "lazy"
        body = {**RING, "alternatives": 3, "max_stretch": 3.0}
        memory, windowed = (ok(c.post("/rasters/ring/route", json=body)) for c in (api, lazy))
        assert windowed["cost_m"] == pytest.approx(memory["cost_m"], rel=1e-12)
        costs = [a["cost_m"] for a in windowed["alternatives"]]
        assert costs == sorted(costs) and costs[-1] <= 3.0 * costs[0] * (1 + 1e-12)
        assert costs[0] == pytest.approx(memory["cost_m"], rel=1e-12)
        for endpoint, q in (("resistance", STEP), ("path/check", CHECK)):
            want = ok(api.post(f"/rasters/ring/{endpoint}", json=q))
            got = ok(lazy.post(f"/rasters/ring/{endpoint}", json=q))
            assert got == want, endpoint
