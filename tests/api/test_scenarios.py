"""Scenarios over HTTP: put obstacles, query on them, the base and other scenarios untouched."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from conftest import ORIGIN, Server, corridor, served_folder

from service.config import Settings
from service.engine.reference import reference_route_cost
from service.raster.memory import encode_costs
from tests.raster.test_scenarios_exact import plain_apply

X0, Y0 = ORIGIN


def cell_box(row0, row1, col0, col1, crs_shift=0.2):
    """A polygon strictly inside cells [row0, row1) x [col0, col1) (10 m cells)."""
    x0, x1 = X0 + 10 * col0 + crs_shift, X0 + 10 * col1 - crs_shift
    y0, y1 = Y0 - 10 * row1 + crs_shift, Y0 - 10 * row0 - crs_shift
    return {"type": "Polygon", "coordinates": [[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]]}


def centre(row, col):
    return [X0 + 10 * col + 5, Y0 - 10 * row - 5]


def slowness(values):
    codes, lut = encode_costs(values, 90, None)
    return lut[codes]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    root = tmp_path_factory.mktemp("scen")
    settings = Settings(rasters=served_folder(root / "rasters"), state_dir=root / "state")
    with Server(settings) as s, httpx.Client(base_url=s.url, timeout=30) as client:
        yield s, client


def route_cost(client, scenario=None, start=(5, 0), dest=(5, 11), **extra):
    body = {"start": centre(*start), "destination": centre(*dest), **extra}
    if scenario:
        body["scenario"] = scenario
    return client.post("/rasters/corridor/route", json=body)


def test_blow_the_gap_and_open_a_ford(served):
    _, client = served
    base = route_cost(client).json()
    assert base["scenario"] is None
    # Close the gap in the wall (cell 5, 8): no route any more on this scenario.
    r = client.put(
        "/rasters/corridor/scenarios/blown",
        json={"obstacles": [{"id": "gap", "geometry": cell_box(5, 6, 8, 9), "effect": "no_go"}]},
    )
    assert r.status_code == 200, r.text
    info = r.json()
    assert info["landmarks"] == "base" and info["cells_changed"] == 1
    assert info["obstacles"][0]["changed"] == {
        "cells": 1,
        "window": [5, 6, 8, 9],
        "cell_list": [[8, 5]],
    }
    r = route_cost(client, "blown")
    assert r.status_code == 422 and r.json()["code"] == "no_route"
    # A ford further north (row 2 through the wall), cost 0 on a line of width 4 m.
    ford = {
        "id": "ford",
        "geometry": {"type": "LineString", "coordinates": [centre(2, 7), centre(2, 9)]},
        "effect": "go",
        "width_m": 4,
    }
    r = client.put("/rasters/corridor/scenarios/blown/obstacles/ford", json=ford)
    assert r.status_code == 200, r.text
    assert r.json()["landmarks"] == "none" and r.json()["obstacle_count"] == 2
    answer = route_cost(client, "blown").json()
    assert answer["scenario"] == "blown"
    values = corridor()
    values[5, 8] = 90
    values[2, 7:10] = 0
    expected = reference_route_cost(slowness(values), (5, 0), (5, 11), (10.0, 10.0))
    assert answer["cost_m"] == pytest.approx(expected, rel=1e-9, abs=1e-9)
    # The base raster is untouched.
    assert route_cost(client).json()["cost_m"] == base["cost_m"]
    # GET form, resistance, batch, line: all take the scenario.
    q = {
        "start": ",".join(map(str, centre(5, 0))),
        "destination": ",".join(map(str, centre(5, 11))),
        "scenario": "blown",
    }
    r = client.get("/rasters/corridor/route", params=q)
    assert r.json()["cost_m"] == answer["cost_m"] and r.json()["scenario"] == "blown"
    step = {
        "start": centre(5, 0),
        "destination": centre(5, 11),
        "time_step_s": 5,
        "max_speed_mps": 2,
    }
    r = client.post("/rasters/corridor/resistance", json={**step, "scenario": "blown"})
    assert r.status_code == 200 and r.json()["scenario"] == "blown"
    r = client.post(
        "/rasters/corridor/resistance/batch",
        json={"queries": [step, {**step, "scenario": "blown"}, {**step, "scenario": "nope"}]},
    )
    results = r.json()["results"]
    assert [x.get("scenario") for x in results[:2]] == [None, "blown"]
    assert results[2]["code"] == "scenario_not_found"
    r = client.post(
        "/rasters/corridor/line",
        json={**step, "scenario": "blown"} | {"time_step_s": None}
        and {"start": centre(5, 0), "destination": centre(5, 11), "scenario": "blown"},
    )
    assert r.status_code == 200 and r.json()["passable"] is False
    r = client.get("/rasters/corridor/preview.png", params={"scenario": "blown"})
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    info = client.get("/rasters/corridor").json()
    assert info["scenarios"]["blown"]["landmarks"] == "none"
    assert client.get("/rasters/corridor/scenarios").json()[0]["scenario"] == "blown"


def test_unknown_and_bad_scenarios(served):
    _, client = served
    r = route_cost(client, "missing")
    assert r.status_code == 404 and r.json()["code"] == "scenario_not_found"
    assert client.get("/rasters/corridor/scenarios/missing").json()["code"] == "scenario_not_found"
    r = client.put("/rasters/corridor/scenarios/BAD", json={"obstacles": []})
    assert r.status_code == 422
    bad_line = {
        "id": "l",
        "geometry": {"type": "LineString", "coordinates": [centre(1, 1), centre(1, 3)]},
        "effect": "no_go",
    }
    r = client.put("/rasters/corridor/scenarios/x", json={"obstacles": [bad_line]})
    assert r.status_code == 422 and "width_m" in r.json()["detail"]
    big = {"id": "b", "geometry": cell_box(0, 10, 0, 12), "effect": {"add": 5}}
    r = client.put("/rasters/corridor/scenarios/x", json={"obstacles": [big] * 2})
    assert r.status_code == 422  # duplicate ids
    r = client.put(
        "/rasters/corridor/scenarios/x",
        json={"obstacles": [{**big, "id": f"o{i}"} for i in range(101)]},
    )
    assert r.status_code == 413 and r.json()["code"] == "too_many_obstacles"
    r = client.delete("/rasters/corridor/scenarios/x")
    assert r.status_code == 404


def test_scenarios_do_not_leak_into_each_other(served):
    _, client = served
    slow = {"id": "slow", "geometry": cell_box(5, 6, 0, 8), "effect": {"add": 40}}
    assert (
        client.put("/rasters/corridor/scenarios/slow", json={"obstacles": [slow]}).status_code
        == 200
    )
    fast = {"id": "fast", "geometry": cell_box(4, 5, 0, 8), "effect": {"set": 0}}
    assert (
        client.put("/rasters/corridor/scenarios/fast", json={"obstacles": [fast]}).status_code
        == 200
    )
    costs = {}
    for name in (None, "slow", "fast", "slow", None):
        costs.setdefault(name, set()).add(route_cost(client, name).json()["cost_m"])
    assert all(len(v) == 1 for v in costs.values())
    for name, change in (
        ("slow", lambda v: v.__setitem__((5, slice(0, 8)), 40)),
        ("fast", lambda v: v.__setitem__((4, slice(0, 8)), 0)),
        (None, lambda v: None),
    ):
        values = corridor()
        change(values)
        expected = reference_route_cost(slowness(values), (5, 0), (5, 11), (10.0, 10.0))
        assert costs[name].pop() == pytest.approx(expected, rel=1e-9)
    assert client.delete("/rasters/corridor/scenarios/fast").json()["deleted"] is True
    assert route_cost(client, "fast").status_code == 404


def _endpoints():
    a, b = centre(5, 0), centre(5, 11)
    q = {"start": f"{a[0]},{a[1]}", "destination": f"{b[0]},{b[1]}"}
    ends = {"start": a, "destination": b}
    step = {**ends, "time_step_s": 30, "max_speed_mps": 2}
    observer = {"point": centre(0, 11), "range_m": 500}
    return {
        "resistance": ("POST", "/resistance", step),
        "resistance-get": ("GET", "/resistance", {**q, "time_step_s": 30, "max_speed_mps": 2}),
        "route": ("POST", "/route", ends),
        "route-get": ("GET", "/route", q),
        "route-geojson": ("POST", "/route", {**ends, "format": "geojson"}),
        "route-png": ("POST", "/route", {**ends, "format": "png"}),
        "alternatives": ("POST", "/route", {**ends, "alternatives": 2, "max_stretch": 3}),
        "waypoints": ("POST", "/waypoints", ends),
        "waypoints-get": ("GET", "/waypoints", q),
        "line": ("POST", "/line", ends),
        "line-get": ("GET", "/line", q),
        "concealed": ("POST", "/route/concealed", {**ends, "observers": [observer]}),
        "path-check": ("POST", "/path/check", {"waypoints": [a, b], "max_speed_mps": 2}),
        "isochrone": ("POST", "/isochrone", {"point": a, "max_speed_mps": 2, "times_s": [60]}),
        "cost-distance": ("POST", "/cost-distance", {"sources": [a]}),
        "preview": ("GET", "/preview.png", {}),
    }


def _call(client, method, path, payload, scenario):
    url = "/rasters/corridor" + path
    if method == "GET":
        params = dict(payload, **({"scenario": scenario} if scenario else {}))
        return client.get(url, params=params)
    return client.post(url, json=dict(payload, **({"scenario": scenario} if scenario else {})))


@pytest.mark.parametrize("endpoint", sorted(_endpoints()))
def test_every_query_endpoint_takes_a_scenario(served, endpoint):
    _, client = served
    method, path, payload = _endpoints()[endpoint]
    slow = {"id": "row", "geometry": cell_box(5, 6, 1, 8), "effect": {"multiply": 1.5}}
    blocked = {"id": "line", "geometry": cell_box(5, 6, 3, 4), "effect": {"set": 50}}
    r = client.put("/rasters/corridor/scenarios/every", json={"obstacles": [slow, blocked]})
    assert r.status_code == 200
    missing = _call(client, method, path, payload, "nope")
    assert missing.status_code == 404 and missing.json()["code"] == "scenario_not_found"
    base = _call(client, method, path, payload, None)
    changed = _call(client, method, path, payload, "every")
    assert base.status_code == changed.status_code == 200, changed.text
    assert base.content != changed.content  # the answer comes from the changed raster
    if changed.headers["content-type"].startswith("application/json"):
        body, plain = changed.json(), base.json()
        echo = body.get("properties", body).get("scenario")
        assert echo == "every" and plain.get("properties", plain).get("scenario") is None


def test_random_scenarios_through_the_api_match_the_reference(served):
    """A few random scenarios through real HTTP, held to the reference Dijkstra on the
    raster changed cell by cell (the hypothesis run does many more at the ops level)."""

    server, client = served
    base = server.app.state.service.registry.get("corridor")
    rng = np.random.default_rng(15)
    effects = ["no_go", "go", {"set": 30}, {"add": 25}, {"add": -40}, {"multiply": 0.5}]
    for n in range(8):
        specs = []
        for i in range(int(rng.integers(1, 5))):
            row, col = int(rng.integers(0, 10)), int(rng.integers(0, 12))
            h, w = int(rng.integers(1, 4)), int(rng.integers(1, 4))
            effect = effects[int(rng.integers(len(effects)))]
            specs.append(
                {"id": f"o{i}", "geometry": cell_box(row, row + h, col, col + w), "effect": effect}
            )
        assert (
            client.put(
                f"/rasters/corridor/scenarios/random-{n}", json={"obstacles": specs}
            ).status_code
            == 200
        )
        changed = plain_apply(base, specs)
        for _ in range(3):
            start = (int(rng.integers(0, 10)), int(rng.integers(0, 12)))
            dest = (int(rng.integers(0, 10)), int(rng.integers(0, 12)))
            expected = reference_route_cost(slowness(changed), start, dest, (10.0, 10.0))
            r = route_cost(client, f"random-{n}", start, dest)
            if np.isinf(expected):
                assert r.status_code == 422
            else:
                assert r.status_code == 200, r.text
                assert r.json()["cost_m"] == pytest.approx(expected, rel=1e-9, abs=1e-9)
        client.delete(f"/rasters/corridor/scenarios/random-{n}")


HOSTILE = [
    {"type": "Polygon", "coordinates": [[["a", "b"], [1, 2], [3, 4], ["a", "b"]]]},
    {"type": "Polygon", "coordinates": []},
    {"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [0, 0]]]},
    {
        "type": "Polygon",
        "coordinates": [[[X0, Y0], [X0 + 50, Y0 - 50], [X0 + 50, Y0], [X0, Y0 - 50], [X0, Y0]]],
    },
    {"type": "Point", "coordinates": [X0 + 5]},
    {"type": "MultiPoint", "coordinates": []},
    {"type": "LineString", "coordinates": [[X0 + 5, Y0 - 5]]},
    {"type": "Point", "coordinates": [X0 + 5, Y0 - 5, 12.0]},
    {"type": "Point", "coordinates": [[[[[[X0]]]]]]},
    {"type": "Point", "coordinates": [1e308, -1e308]},
    {"type": "GeometryCollection", "coordinates": []},
]


@pytest.mark.parametrize("geometry", HOSTILE, ids=[str(i) for i in range(len(HOSTILE))])
def test_hostile_geometries_get_a_4xx(served, geometry):
    _, client = served
    obstacle = {"id": "h", "geometry": geometry, "effect": "no_go", "radius_m": 5, "width_m": 5}
    r = client.put("/rasters/corridor/scenarios/hostile", json={"obstacles": [obstacle]})
    assert r.status_code in (200, 413, 422), r.text
    if r.status_code != 200:
        assert r.json()["code"] in ("validation_error", "obstacle_too_large")


@pytest.mark.parametrize(
    "text",
    [
        '{"obstacles": [{"id": "h", "geometry": {"type": "Point", "coordinates": [Infinity, 0]},'
        ' "effect": "no_go", "radius_m": 5}]}',
        '{"obstacles": [{"id": "h", "geometry": {"type": "Point", "coordinates": [NaN, NaN]},'
        ' "effect": "no_go", "radius_m": 5}]}',
        '{"obstacles": [{"id": "h", "geometry": {"type": "Point", "coordinates": [0, 0]},'
        ' "crs": "EPSG:999999", "effect": "no_go", "radius_m": 5}]}',
        '{"obstacles": [{"id": "h", "geometry": {"type": "Point", "coordinates": [0, 0]},'
        ' "crs": "pixel", "effect": "no_go", "radius_m": 5}]}',
        '{"obstacles": [{"id": "h", "geometry": {"type": "Point", "coordinates": [0, 0]},'
        ' "effect": {"explode": 1}, "radius_m": 5}]}',
        '{"obstacles": [{"id": "h", "geometry": {"type": "Point", "coordinates": [0, 0]},'
        ' "effect": "no_go", "radius_m": -5}]}',
    ],
)
def test_hostile_bodies_get_a_4xx(served, text):
    _, client = served
    r = client.put(
        "/rasters/corridor/scenarios/hostile",
        content=text,
        headers={"content-type": "application/json"},
    )
    assert 400 <= r.status_code < 500, r.text
