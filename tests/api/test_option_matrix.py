"""Every route-like endpoint x every combination of route options, against a real uvicorn.

Each answer must echo the options it was computed with, and its costs must equal those
of the plain reference Dijkstra on the graph those options describe (8 or 16
neighbours, corner cutting, planar or 3-D lengths). A combination an endpoint does not
offer must be a 422 whose code names it (``unsupported_combination``).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import ORIGIN, corridor, corridor_heights

from service.engine.alternatives import shared_share
from service.engine.grid import grid_from_slowness
from service.engine.paths import Graph, path_cost, step_lengths
from service.engine.reference import reference_path_cost, reference_route_cost

X0, Y0 = ORIGIN
RES = (10.0, 10.0)
START_CELL, DEST_CELL = (1, 1), (8, 10)  # (row, col): the route must pass the wall's gap
START = [X0 + 15.0, Y0 - 15.0]
DEST = [X0 + 105.0, Y0 - 85.0]
SPEED = 2.0

COMBINATIONS = list(itertools.product([8, 16], [False, True], [False, True]))
IDS = [f"n{n}-{'slope' if s else 'planar'}-{'cut' if c else 'nocut'}" for n, s, c in COMBINATIONS]


def slowness() -> np.ndarray:
    values = corridor().astype(np.float64)
    with np.errstate(divide="ignore"):
        s = 1.0 / (1.0 - values / 90.0)
    s[values >= 90] = np.inf
    return s


def reference(neighbours, slope, cut, start=START_CELL, dest=DEST_CELL) -> float:
    return reference_route_cost(
        slowness(), start, dest, RES, cut, neighbours, corridor_heights() if slope else None
    )


def cells_of(path) -> np.ndarray:
    xy = np.asarray(path, dtype=np.float64)
    cols = np.floor((xy[:, 0] - X0) / RES[0]).astype(np.int64)
    rows = np.floor((Y0 - xy[:, 1]) / RES[1]).astype(np.int64)
    return np.column_stack((rows, cols))


def options(neighbours, slope, cut) -> dict:
    return {"neighbours": neighbours, "slope_distance": slope, "corner_cutting": cut}


def assert_echo(answer: dict, neighbours, slope, cut) -> None:
    assert (answer["neighbours"], answer["slope_distance"], answer["corner_cutting"]) == (
        neighbours,
        slope,
        cut,
    ), answer


def ok(resp) -> dict:
    assert resp.status_code == 200, resp.text
    return resp.json()


def assert_route_measured(route: dict, neighbours, slope) -> None:
    """cost_m and length_m of a listed path are its own, on the graph the options ask for."""
    cells = cells_of(route["path"])
    heights = corridor_heights() if slope else None
    assert route["cost_m"] == pytest.approx(
        reference_path_cost(cells, slowness(), RES, heights), rel=1e-9
    )
    lengths = step_lengths(cells, RES, Graph(neighbours=neighbours, elevation=heights))
    assert route["length_m"] == pytest.approx(float(lengths.sum()), rel=1e-9)
    if neighbours == 8:
        assert (np.abs(np.diff(cells, axis=0)) <= 1).all()


def assert_shares(routes: list[dict]) -> None:
    """Each route's shared_share is its largest with a cheaper one (the optimum's is 0)."""
    paths = [cells_of(r["path"]) for r in routes]
    costs = [r["cost_m"] for r in routes]
    assert costs == sorted(costs)
    for i, route in enumerate(routes):
        want = max(
            (
                max(
                    shared_share(paths[i], paths[j], 3, (10, 12), RES),
                    shared_share(paths[j], paths[i], 3, (10, 12), RES),
                )
                for j in range(i)
            ),
            default=0.0,
        )
        assert route["shared_share"] == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("alternatives", [1, 3])
@pytest.mark.parametrize("endpoint", ["route", "waypoints"])
def test_route_and_waypoints(api, endpoint, alternatives, neighbours, slope, cut):
    body = {
        "start": START,
        "destination": DEST,
        "max_speed_mps": SPEED,
        "alternatives": alternatives,
        "max_stretch": 2.0,
        "max_shared": 0.9,
        "epsilon_m": 5.0,
        **options(neighbours, slope, cut),
    }
    if endpoint == "route":
        body.pop("epsilon_m")
    answer = ok(api.post(f"/rasters/corridor/{endpoint}", json=body))
    assert_echo(answer, neighbours, slope, cut)
    best = reference(neighbours, slope, cut)
    assert answer["cost_m"] == pytest.approx(best, rel=1e-9)
    assert answer["travel_time_s"] == pytest.approx(best / SPEED, rel=1e-9)
    if endpoint == "route":
        assert_route_measured(answer, neighbours, slope)
    if alternatives == 1:
        assert "alternatives" not in answer
        return
    assert answer["alternatives_requested"] == alternatives
    routes = answer["alternatives"]
    assert 1 <= len(routes) <= alternatives
    assert routes[0]["cost_m"] == answer["cost_m"]
    assert all(best * (1 - 1e-9) <= r["cost_m"] <= 2.0 * best * (1 + 1e-9) for r in routes)
    if endpoint == "route":
        for route in routes:
            assert_route_measured(route, neighbours, slope)
        assert_shares(routes)


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("alternatives", [1, 3])
def test_route_geojson(api, alternatives, neighbours, slope, cut):
    body = {
        "start": START,
        "destination": DEST,
        "format": "geojson",
        "alternatives": alternatives,
        **options(neighbours, slope, cut),
    }
    answer = ok(api.post("/rasters/corridor/route", json=body))
    summary = answer["properties"]
    assert_echo(summary, neighbours, slope, cut)
    assert summary["cost_m"] == pytest.approx(reference(neighbours, slope, cut), rel=1e-9)
    expected_type = "FeatureCollection" if alternatives > 1 else "Feature"
    assert answer["type"] == expected_type


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("alternatives", [1, 3])
def test_route_png(api, alternatives, neighbours, slope, cut):
    body = {
        "start": START,
        "destination": DEST,
        "format": "png",
        "alternatives": alternatives,
        **options(neighbours, slope, cut),
    }
    resp = api.post("/rasters/corridor/route", json=body)
    if alternatives > 1:
        assert resp.status_code == 422 and resp.json()["code"] == "unsupported_combination"
        assert "png" in resp.json()["detail"]
        return
    assert resp.status_code == 200 and resp.content.startswith(b"\x89PNG")


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("batch", [False, True])
def test_resistance_walks_the_route_of_the_options(api, batch, neighbours, slope, cut):
    """A step long enough to arrive takes exactly the route's travel time and length."""
    body = {
        "start": START,
        "destination": DEST,
        "time_step_s": 10_000,
        "max_speed_mps": SPEED,
        **options(neighbours, slope, cut),
    }
    if batch:
        answer = ok(api.post("/rasters/corridor/resistance/batch", json={"queries": [body]}))[
            "results"
        ][0]
        assert answer["ok"] is True
    else:
        answer = ok(api.post("/rasters/corridor/resistance", json=body))
    assert_echo(answer, neighbours, slope, cut)
    route = ok(
        api.post(
            "/rasters/corridor/route",
            json={"start": START, "destination": DEST, **options(neighbours, slope, cut)},
        )
    )
    assert answer["reached_destination"] is True
    assert answer["time_s"] == pytest.approx(reference(neighbours, slope, cut) / SPEED, rel=1e-9)
    assert answer["distance_m"] == pytest.approx(route["length_m"], rel=1e-9)


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("alternatives", [1, 3])
def test_concealed(api, alternatives, neighbours, slope, cut):
    """With exposure weight 0 the concealed route is the plain one: costs equal the
    reference, lengths are those of the options' graph."""
    body = {
        "start": START,
        "destination": DEST,
        "max_speed_mps": SPEED,
        "observers": [{"point": [X0 + 35.0, Y0 - 55.0], "range_m": 60}],
        "exposure_weight": 0,
        "alternatives": alternatives,
        "max_stretch": 2.0,
        "max_shared": 0.9,
        **options(neighbours, slope, cut),
    }
    answer = ok(api.post("/rasters/corridor/route/concealed", json=body))
    assert_echo(answer, neighbours, slope, cut)
    best = reference(neighbours, slope, cut)
    assert answer["cost_m"] == pytest.approx(best, rel=1e-9)
    assert answer["weighted_cost_m"] == pytest.approx(best, rel=1e-9)
    assert_route_measured(answer, neighbours, slope)
    if alternatives > 1:
        assert answer["alternatives"][0]["cost_m"] == answer["cost_m"]
        for route in answer["alternatives"]:
            assert_route_measured(route, neighbours, slope)


def test_concealed_weighs_exposure_on_the_options_graph(api):
    """With a weight, the search cost is the reference on slowness x (1 + w visible)."""
    observer = [X0 + 35.0, Y0 - 55.0]
    for neighbours, slope, cut in COMBINATIONS:
        body = {
            "start": START,
            "destination": DEST,
            "observers": [{"point": observer, "range_m": 60}],
            "exposure_weight": 3,
            **options(neighbours, slope, cut),
        }
        answer = ok(api.post("/rasters/corridor/route/concealed", json=body))
        mask = api.get(
            "/rasters/corridor/viewshed.tif",
            params={"observer": f"{observer[0]},{observer[1]}", "range_m": 60},
        )
        visible = _visible(mask.content)
        weighted = slowness() * (1 + 3 * visible)
        heights = corridor_heights() if slope else None
        want = reference_route_cost(weighted, START_CELL, DEST_CELL, RES, cut, neighbours, heights)
        assert answer["weighted_cost_m"] == pytest.approx(want, rel=1e-9)
        cells = cells_of(answer["path"])
        graph = Graph(cut, neighbours, heights)
        real = path_cost(cells, grid_from_slowness(slowness()), RES, graph)
        assert answer["cost_m"] == pytest.approx(real, rel=1e-9)
        assert answer["exposed_cost_m"] == pytest.approx(
            (answer["weighted_cost_m"] - real) / 3, rel=1e-6, abs=1e-9
        )


def _visible(tiff: bytes) -> np.ndarray:
    import rasterio
    from rasterio.io import MemoryFile

    with MemoryFile(tiff) as memory, memory.open() as src:
        part = src.read(1).astype(bool)
        col0 = round((src.transform.c - X0) / RES[0])
        row0 = round((Y0 - src.transform.f) / RES[1])
    assert isinstance(src, rasterio.io.DatasetReader)
    visible = np.zeros((10, 12), dtype=bool)
    visible[row0 : row0 + part.shape[0], col0 : col0 + part.shape[1]] = part
    return visible


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
def test_path_check_detours_on_the_options_graph(api, neighbours, slope, cut):
    body = {
        "waypoints": [START, [X0 + 105.0, Y0 - 15.0], DEST],
        "max_speed_mps": SPEED,
        **options(neighbours, slope, cut),
    }
    answer = ok(api.post("/rasters/corridor/path/check", json=body))
    assert_echo(answer, neighbours, slope, cut)
    leg = answer["legs"][0]  # straight through the wall: blocked, with a detour
    assert leg["passable"] is False
    want = reference(neighbours, slope, cut, START_CELL, (1, 10))
    assert leg["detour"]["cost_m"] == pytest.approx(want, rel=1e-9)
    assert leg["detour"]["travel_time_s"] == pytest.approx(want / SPEED, rel=1e-9)


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("endpoint", ["isochrone", "cost-distance"])
def test_reach_honours_or_refuses(api, endpoint, neighbours, slope, cut):
    body = {"corner_cutting": cut, "neighbours": neighbours, "slope_distance": slope}
    if endpoint == "isochrone":
        body.update(point=START, max_speed_mps=1.0, times_s=[60.0])
    else:
        body.update(sources=[START], max_cost_m=60.0)
    resp = api.post(f"/rasters/corridor/{endpoint}", json=body)
    if neighbours == 16 or slope:
        assert resp.status_code == 422, resp.text
        assert resp.json()["code"] == "unsupported_combination"
        assert ("neighbours 16" if neighbours == 16 else "slope_distance") in resp.json()["detail"]
        return
    assert resp.status_code == 200, resp.text
    if endpoint == "isochrone":
        answer = resp.json()
        assert_echo(answer, neighbours, slope, cut)
        s = slowness()
        reach = sum(
            reference(8, False, cut, START_CELL, (r, c)) <= 60.0
            for r in range(10)
            for c in range(12)
            if math.isfinite(s[r, c])
        )
        assert answer["features"][0]["properties"]["cells"] == reach


def test_default_raster_16_neighbours_with_alternatives(default_server):
    """Alternatives kept neither neighbours nor slope_distance: the Göteborg case."""
    import httpx

    body = {"start": [314575.0, 6405775.0], "destination": [319575.0, 6395775.0]}
    with httpx.Client(base_url=default_server.url, timeout=120) as api:
        single = ok(api.post("/rasters/goteborg/route", json={**body, "neighbours": 16}))
        both = ok(
            api.post("/rasters/goteborg/route", json={**body, "neighbours": 16, "alternatives": 2})
        )
    assert both["neighbours"] == 16
    assert both["cost_m"] == pytest.approx(single["cost_m"], rel=1e-12)
    assert both["alternatives"][0]["cost_m"] == pytest.approx(single["cost_m"], rel=1e-12)
