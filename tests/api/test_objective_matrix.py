"""``objective`` on every route-taking endpoint x every route option, against a real uvicorn
serving a raster composed from a layer stack.

Each answer must echo the objective, and its optimum must equal the plain reference
Dijkstra on ``slowness * (1 + 2 seen - 0.4 forest + 0.5 track)`` (by plain loops) on the
graph the options describe, on the raster as a scenario changes it, from the point a
snapped endpoint moved to. Its terms add up to that optimum.
"""

from __future__ import annotations

import itertools
import shutil

import httpx
import numpy as np
import pytest
from affine import Affine
from conftest import DEFAULT_RASTERS, ORIGIN, Server
from rasterio.crs import CRS

from service.build.grid import Grid
from service.build.layers import FeatureClass, Layers, write_stack
from service.config import Settings
from service.engine.reference import reference_objective_slowness
from service.engine.reference_points import reference_point_route
from service.engine.reference_slope import reference_slope_route
from service.raster.registry import Registry

X0, Y0 = ORIGIN
RES = 10.0
SAMPLING = (RES, RES)
ROWS, COLS = 12, 14
NAME = "field-infantry"
OBSERVER = [X0 + 65.0, Y0 - 35.0]  # on the hill
OBJECTIVE = {
    "time": 1,
    "exposure": {"weight": 2, "observers": [{"point": OBSERVER, "range_m": 200}]},
    "layer": {"forest": -0.4, "track": 0.5},
}
START = [X0 + 15.0, Y0 - 15.0]
DEST = [X0 + 122.0, Y0 - 27.0]
WET = [X0 + 95.0, Y0 - 35.0]  # in the water: snapped
FORD = {  # a ford across the water at row 4 (touches only cell col 9, row 4)
    "obstacles": [
        {
            "id": "ford",
            "effect": "go",
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    [
                        [X0 + 92, Y0 - 42],
                        [X0 + 98, Y0 - 42],
                        [X0 + 98, Y0 - 48],
                        [X0 + 92, Y0 - 48],
                        [X0 + 92, Y0 - 42],
                    ]
                ],
            },
        }
    ]
}
FORD_CELL = (4, 9)


def stack_arrays():
    heights = np.full((ROWS, COLS), 10.0, dtype=np.float32)
    heights[2:5, 5:8] = 14.0
    heights[3, 6] = 18.0
    forest = np.zeros((ROWS, COLS), dtype=np.uint8)
    forest[6:9, :9] = 100
    forest[:, 10:13] = 50
    features = np.zeros((ROWS, COLS), dtype=np.uint32)
    features[:10, 9] |= 2  # water, bit 1
    features[10, :] |= 1  # the track, bit 0 (crosses the water on a bridge)
    return heights, forest, features


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    folder = tmp_path_factory.mktemp("objective") / "rasters"
    folder.mkdir()
    (folder / "profiles").mkdir()
    shutil.copy(DEFAULT_RASTERS / "profiles" / "infantry.toml", folder / "profiles")
    heights, forest, features = stack_arrays()
    grid = Grid(CRS.from_epsg(3006), Affine(RES, 0, X0, 0, -RES, Y0), COLS, ROWS)
    classes = (
        FeatureClass("road", "track", 0, "test", 5.0),
        FeatureClass("area", "water", 1, "test"),
    )
    write_stack(
        folder / "field.layers",
        Layers(grid, heights, forest, features, classes, sea_level_m=None, sources=("test",)),
    )
    settings = Settings(rasters=folder, state_dir=folder.parent / "state")
    with Server(settings) as s, httpx.Client(base_url=s.url, timeout=60) as client:
        ok(client.put(f"/rasters/{NAME}/scenarios/ford", json=FORD))
        client.raster = Registry.from_folder(folder).get(NAME)
        yield client


def ok(resp) -> dict:
    assert resp.status_code == 200, resp.text
    return resp.json()


def visible(client) -> np.ndarray:
    import rasterio.io

    tif = client.get(
        f"/rasters/{NAME}/viewshed.tif",
        params={"observer": f"{OBSERVER[0]},{OBSERVER[1]}", "range_m": 200},
    )
    with rasterio.io.MemoryFile(tif.content) as memory, memory.open() as src:
        part = src.read(1).astype(bool)
        col0 = round((src.transform.c - X0) / RES)
        row0 = round((Y0 - src.transform.f) / RES)
    seen = np.zeros((ROWS, COLS), dtype=bool)
    seen[row0 : row0 + part.shape[0], col0 : col0 + part.shape[1]] = part
    return seen


def combined(client, scenario: bool) -> np.ndarray:
    """The objective's slowness, by plain loops, on the raster (or the scenario's)."""
    slowness = client.raster.slowness.copy()
    if scenario:
        slowness[FORD_CELL] = 1.0  # cost 0
    _, forest, features = stack_arrays()
    terms = [
        (2.0, visible(client).astype(float)),
        (-0.4, forest / 100.0),
        (0.5, (features & 1).astype(float)),
    ]
    return reference_objective_slowness(slowness, 1.0, terms)


def centre(point) -> tuple[float, float]:
    return ((Y0 - point[1]) / RES - 0.5, (point[0] - X0) / RES - 0.5)


def cell(point) -> tuple[int, int]:
    return (int((Y0 - point[1]) // RES), int((point[0] - X0) // RES))


def reference(client, p, q, neighbours, slope, cut, scenario) -> float:
    s = combined(client, scenario)
    if slope:
        heights = client.raster.elevation
        return reference_slope_route(s, heights, centre(p), centre(q), SAMPLING, cut, neighbours)
    return reference_point_route(s, centre(p), centre(q), SAMPLING, cut, neighbours)


def assert_block(block: dict, answer_cost: float | None = None) -> None:
    assert (block["time"], block["exposure_weight"]) == (1.0, 2.0)
    assert block["layer"] == {"forest": -0.4, "track": 0.5}
    total = (
        block["time_cost_m"]
        + 2 * block["exposed_cost_m"]
        - 0.4 * block["layer_cost_m"]["forest"]
        + 0.5 * block["layer_cost_m"]["track"]
    )
    assert block["cost_m"] == pytest.approx(total, rel=1e-9)
    if answer_cost is not None:
        assert block["time_cost_m"] == answer_cost


COMBINATIONS = list(itertools.product([8, 16], [False, True], [False, True]))
IDS = [f"n{n}-{'slope' if s else 'planar'}-{'cut' if c else 'nocut'}" for n, s, c in COMBINATIONS]


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("alternatives", [1, 3])
@pytest.mark.parametrize("scenario", [False, True], ids=["base", "scenario"])
@pytest.mark.parametrize("snap", [False, True], ids=["exact", "snapped"])
@pytest.mark.parametrize("endpoint", ["route", "waypoints"])
def test_route_and_waypoints(field, endpoint, snap, scenario, alternatives, neighbours, slope, cut):
    body = {
        "start": START,
        "destination": WET if snap else DEST,
        "max_speed_mps": 2.0,
        "objective": OBJECTIVE,
        "neighbours": neighbours,
        "slope_distance": slope,
        "corner_cutting": cut,
        "alternatives": alternatives,
        "max_stretch": 2.0,
        "max_shared": 0.9,
        "snap": snap,
    }
    if scenario:
        body["scenario"] = "ford"
    answer = ok(field.post(f"/rasters/{NAME}/{endpoint}", json=body))
    assert (answer["neighbours"], answer["slope_distance"], answer["corner_cutting"]) == (
        neighbours,
        slope,
        cut,
    )
    assert answer["scenario"] == ("ford" if scenario else None)
    dest = DEST
    if snap:
        assert answer["snapped_destination"] is not None
        dest = answer["snapped_destination"]["point"]
    want = reference(field, START, dest, neighbours, slope, cut, scenario)
    block = answer["objective"]
    assert block["cost_m"] == pytest.approx(want, rel=1e-9)
    assert block["total_s"] == pytest.approx(want / 2.0, rel=1e-9)
    assert_block(block, answer["cost_m"])
    if alternatives > 1:
        routes = answer["alternatives"]
        assert routes[0]["objective"] == block
        for other in routes:
            assert_block(other["objective"], other["cost_m"])
            assert other["objective"]["cost_m"] >= block["cost_m"] * (1 - 1e-9)


def test_the_objective_changes_the_route_and_the_plain_one_stays(field):
    """The objective's route differs from time's; the plain route (answered by the
    router's reuse cache) is untouched by an objective asked before and after it."""
    body = {"start": START, "destination": DEST, "max_speed_mps": 2.0}
    plain = ok(field.post(f"/rasters/{NAME}/route", json=body))
    weighted = ok(field.post(f"/rasters/{NAME}/route", json={**body, "objective": OBJECTIVE}))
    again = ok(field.post(f"/rasters/{NAME}/route", json=body))
    assert plain["objective"] is None and again == plain
    assert weighted["path"] != plain["path"]
    s = field.raster.slowness
    assert plain["cost_m"] == pytest.approx(
        reference_point_route(s, centre(START), centre(DEST), SAMPLING), rel=1e-9
    )
    # The plain route's terms (every weight 0 but time's: the plain route itself) weighed
    # by the objective cost more than the objective's optimum.
    zero = {
        "time": 1,
        "exposure": {**OBJECTIVE["exposure"], "weight": 0},
        "layer": {"forest": 0, "track": 0},
    }
    terms = ok(field.post(f"/rasters/{NAME}/route", json={**body, "objective": zero}))
    assert terms["path"] == plain["path"]
    t = terms["objective"]
    plain_total = (
        t["time_cost_m"]
        + 2 * t["exposed_cost_m"]
        - 0.4 * t["layer_cost_m"]["forest"]
        + 0.5 * t["layer_cost_m"]["track"]
    )
    assert weighted["cost_m"] > plain["cost_m"]
    assert weighted["objective"]["cost_m"] < plain_total


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("how", ["single", "batch", "then"])
@pytest.mark.parametrize("scenario", [False, True], ids=["base", "scenario"])
def test_resistance_walks_the_objective_route(field, how, scenario, neighbours, slope, cut):
    """A step long enough to arrive takes the objective route's travel time exactly."""
    options = {"neighbours": neighbours, "slope_distance": slope, "corner_cutting": cut}
    if scenario:
        options["scenario"] = "ford"
    body = {
        "start": START,
        "destination": DEST,
        "time_step_s": 100_000,
        "max_speed_mps": 2.0,
        "objective": OBJECTIVE,
        **options,
    }
    legs = [(START, DEST)]
    if how == "then":
        body["then"] = [START]
        legs.append((DEST, START))
    if how == "batch":
        scenario_field = {"scenario": body.pop("scenario")} if scenario else {}
        batch = {"queries": [body], **scenario_field}
        answer = ok(field.post(f"/rasters/{NAME}/resistance/batch", json=batch))["results"][0]
        assert answer["ok"] is True, answer
    else:
        answer = ok(field.post(f"/rasters/{NAME}/resistance", json=body))
    assert answer["objective"] == {"time": 1.0, "exposure_weight": 2.0, "layer": OBJECTIVE["layer"]}
    assert answer["reached_destination"] is True
    seconds = 0.0
    for a, b in legs:
        route = {"start": a, "destination": b, "max_speed_mps": 2.0, **options}
        seconds += ok(field.post(f"/rasters/{NAME}/route", json={**route, "objective": OBJECTIVE}))[
            "travel_time_s"
        ]
    assert answer["time_s"] == pytest.approx(seconds, rel=1e-9)


@pytest.mark.parametrize(("neighbours", "slope", "cut"), COMBINATIONS, ids=IDS)
def test_path_check_detours_by_the_objective(field, neighbours, slope, cut):
    body = {
        "waypoints": [START, DEST],  # straight across the water: blocked
        "max_speed_mps": 2.0,
        "objective": OBJECTIVE,
        "neighbours": neighbours,
        "slope_distance": slope,
        "corner_cutting": cut,
    }
    answer = ok(field.post(f"/rasters/{NAME}/path/check", json=body))
    assert answer["objective"]["layer"] == OBJECTIVE["layer"]
    detour = answer["legs"][0]["detour"]
    want = reference(field, START, DEST, neighbours, slope, cut, False)
    assert detour["objective"]["cost_m"] == pytest.approx(want, rel=1e-9)
    assert_block(detour["objective"], detour["cost_m"])


def test_concealed_endpoint_is_the_objective_of_time_and_exposure(field):
    body = {"start": START, "destination": DEST, "max_speed_mps": 2.0}
    exposure = OBJECTIVE["exposure"]
    concealed = ok(
        field.post(
            f"/rasters/{NAME}/route/concealed",
            json={**body, "observers": exposure["observers"], "exposure_weight": 2},
        )
    )
    objective = {"time": 1, "exposure": exposure}
    routed = ok(field.post(f"/rasters/{NAME}/route", json={**body, "objective": objective}))
    assert "objective" not in concealed  # its answer is as it was
    assert routed["path"] == concealed["path"] and routed["cost_m"] == concealed["cost_m"]
    assert routed["objective"]["cost_m"] == concealed["weighted_cost_m"]
    assert routed["objective"]["exposed_cost_m"] == pytest.approx(
        concealed["exposed_cost_m"], rel=1e-9
    )
    assert routed["objective"]["exposed_time_s"] == pytest.approx(
        concealed["exposed_time_s"], rel=1e-9
    )


def test_geojson_and_png_carry_the_objective(field):
    body = {"start": START, "destination": DEST, "objective": OBJECTIVE}
    feature = ok(field.post(f"/rasters/{NAME}/route", json={**body, "format": "geojson"}))
    assert_block(feature["properties"]["objective"], feature["properties"]["cost_m"])
    collection = ok(
        field.post(
            f"/rasters/{NAME}/route",
            json={**body, "format": "geojson", "alternatives": 2, "max_stretch": 2},
        )
    )
    for f in collection["features"]:
        assert_block(f["properties"]["objective"], f["properties"]["cost_m"])
    png = field.post(f"/rasters/{NAME}/route", json={**body, "format": "png"})
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG")


@pytest.mark.parametrize(
    ("objective", "code", "needles"),
    [
        ({"layer": {"forst": 1}}, "unknown_layer", ["'forst'", "forest", "track", "water"]),
        ({"layer": {"forest": -1.0}}, "invalid_objective", ["layer forest", "cell [col"]),
        ({"time": 0}, "invalid_objective", ["time weight 0"]),
        ({"time": 0.2, "exposure": {"weight": -0.5, "observers": [{"point": OBSERVER}]}},
         "invalid_objective", ["exposure -0.5", "cell [col"]),
        ({"layer": {"Forest!": 1}}, "validation_error", ["objective.layer"]),
        ({"time": 1e6}, "validation_error", ["objective.time"]),
        ({"weight": 3}, "validation_error", ["objective.weight"]),
    ],
)  # fmt: skip
@pytest.mark.parametrize("endpoint", ["route", "waypoints", "resistance", "batch", "path/check"])
def test_bad_objectives_are_refused_with_their_code(field, endpoint, objective, code, needles):
    body = {"start": START, "destination": DEST, "max_speed_mps": 2.0, "objective": objective}
    if endpoint in ("resistance", "batch"):
        body["time_step_s"] = 60
    if endpoint == "path/check":
        body = {
            "waypoints": [START, DEST],
            **{k: v for k, v in body.items() if k not in ("start", "destination")},
        }
    if endpoint == "batch":
        resp = field.post(f"/rasters/{NAME}/resistance/batch", json={"queries": [body]})
        answer = ok(resp)["results"][0]
        assert answer["ok"] is False and answer["code"] == code, answer
        detail = answer["detail"]
    else:
        resp = field.post(f"/rasters/{NAME}/{endpoint}", json=body)
        assert resp.status_code == 422, resp.text
        assert resp.json()["code"] == code
        detail = resp.json()["detail"]
    for needle in needles:
        assert needle in detail, detail


def test_layer_terms_on_a_raster_without_a_stack(default_server):
    with httpx.Client(base_url=default_server.url, timeout=60) as client:
        body = {
            "start": [314575.0, 6405775.0],
            "destination": [319575.0, 6395775.0],
            "objective": {"layer": {"slope": 0.01}},
        }
        resp = client.post("/rasters/goteborg/route", json=body)
        assert resp.status_code == 422 and resp.json()["code"] == "no_layers"
        assert "no layer stack" in resp.json()["detail"]
        layers = ok(client.get("/rasters/goteborg-infantry"))["layers"]
        assert layers == ["slope"] and ok(client.get("/rasters/goteborg"))["layers"] is None
        assert ok(client.post("/rasters/goteborg-infantry/route", json=body))["objective"]


def test_get_forms_refuse_an_objective_query(field):
    params = {"start": "600015,6699985", "destination": "600122,6699973", "objective": "{}"}
    resp = field.get(f"/rasters/{NAME}/route", params=params)
    assert resp.status_code == 422 and "objective" in resp.json()["detail"]
