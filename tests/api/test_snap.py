"""Snapping endpoints (``snap``, ``snap_max_m``): every route-like endpoint through a real
server, and the snapped cell against a brute-force nearest cell on random rasters."""

from __future__ import annotations

import math

import httpx
import numpy as np
import pytest
from conftest import ORIGIN, Server, write_raster
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.config import Settings
from service.errors import NoRoute
from service.ops.endpoints import Endpoints
from service.ops.options import RouteOptions
from service.ops.snapping import nearest_cell, snap_ends
from service.raster.files import load_raster

X0, Y0 = ORIGIN
INSIDE = 0.001


def field() -> np.ndarray:
    """12 x 14, cost 10: a NO-GO ring round a 2 x 2 pocket, and a NO-GO sea in the NE."""
    a = np.full((12, 14), 10, dtype=np.uint8)
    a[1:5, 1:5] = 90
    a[2:4, 2:4] = 10
    a[0:6, 9:14] = 90
    return a


def xy(col: float, row: float) -> list[float]:
    """The map point at fractional (col, row) of the 10 m field."""
    return [X0 + 10.0 * col, Y0 - 10.0 * row]


SEA = xy(10.5, 2.5)  # 15 m east of the land cell (col 8, row 2)
LAND = xy(0.5, 8.5)
FAR_LAND = xy(7.5, 8.5)
POCKET = xy(2.3, 2.2)  # nearest outside cell: (col 2, row 0), 12 m north
DEEP_SEA = xy(13.5, 0.5)  # 45 m from the nearest land cell
SNAPPED_SEA = {"point": [X0 + 90.0 - INSIDE, SEA[1]], "col": 8, "row": 2}
SNAPPED_POCKET = {"point": [POCKET[0], Y0 - 10.0 + INSIDE], "col": 2, "row": 0}


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    folder = tmp_path_factory.mktemp("snap") / "rasters"
    folder.mkdir()
    write_raster(folder / "field.tif", field())
    write_raster(folder / "field.elevation.tif", np.zeros((12, 14), dtype=np.float32))
    with Server(Settings(rasters=folder)) as server:
        with httpx.Client(base_url=server.url + "/rasters/field", timeout=30) as client:
            yield client


def same_snap(got: dict | None, want: dict, distance: float) -> None:
    assert got is not None
    assert got["point"] == pytest.approx(want["point"], abs=1e-6)
    assert (got["col"], got["row"]) == (want["col"], want["row"])
    assert got["distance_m"] == pytest.approx(distance, abs=1e-6)


def query(body: dict) -> dict:
    """The GET form's query string of a body."""
    out = {}
    for key, value in body.items():
        if isinstance(value, bool):
            out[key] = str(value).lower()
        elif isinstance(value, list) and value and isinstance(value[0], list):
            out[key] = ";".join(f"{p[0]},{p[1]}" for p in value)
        elif isinstance(value, list):
            out[key] = f"{value[0]},{value[1]}"
        else:
            out[key] = value
    return out


STEP = {"time_step_s": 60.0, "max_speed_mps": 2.0}
OBSERVERS = {"observers": [{"point": FAR_LAND}]}

#: (method, endpoint, extra body fields, where the answer's snap echo is)
ENDPOINTS = [
    ("post", "route", {}, ()),
    ("get", "route", {}, ()),
    ("post", "waypoints", {}, ()),
    ("get", "waypoints", {}, ()),
    ("post", "route/concealed", OBSERVERS, ()),
    ("post", "route", {"format": "geojson"}, ("properties",)),
    ("post", "route", {"alternatives": 2}, ()),
]


def call(api, method: str, endpoint: str, body: dict) -> httpx.Response:
    if method == "post":
        return api.post(f"/{endpoint}", json=body)
    return api.get(f"/{endpoint}", params=query(body))


def dig(answer: dict, keys) -> dict:
    for key in keys:
        answer = answer[key]
    return answer


@pytest.mark.parametrize("method,endpoint,extra,where", ENDPOINTS)
def test_routes_snap_a_no_go_start_and_a_pocket_destination(api, method, endpoint, extra, where):
    body = {"start": SEA, "destination": LAND, **extra}
    refused = call(api, method, endpoint, body)
    assert refused.status_code == 422 and refused.json()["code"] == "endpoint_no_go"
    answer = dig(call(api, method, endpoint, {**body, "snap": True}).json(), where)
    same_snap(answer["snapped_start"], SNAPPED_SEA, 15.0 + INSIDE)
    assert answer["snapped_destination"] is None
    assert (answer["start_cell"]["col"], answer["start_cell"]["row"]) == (8, 2)

    body = {"start": FAR_LAND, "destination": POCKET, **extra}
    refused = call(api, method, endpoint, body)
    assert refused.status_code == 422 and refused.json()["code"] == "no_route"
    answer = dig(call(api, method, endpoint, {**body, "snap": True}).json(), where)
    same_snap(answer["snapped_destination"], SNAPPED_POCKET, 12.0 + INSIDE)
    assert answer["snapped_start"] is None


@pytest.mark.parametrize("method,endpoint,extra,where", ENDPOINTS)
def test_snap_max_m_bounds_the_snap(api, method, endpoint, extra, where):
    body = {"start": DEEP_SEA, "destination": LAND, "snap": True, **extra}
    for limit, shown in ((None, "30"), (10.0, "10")):
        out = call(
            api, method, endpoint, {**body, **({} if limit is None else {"snap_max_m": limit})}
        )
        assert out.status_code == 422 and out.json()["code"] == "no_route"
        detail = out.json()["detail"]
        assert "45.00 m away" in detail and f"snap_max_m {shown} m" in detail, detail
    answer = dig(call(api, method, endpoint, {**body, "snap_max_m": 50}).json(), where)
    assert answer["snapped_start"]["distance_m"] == pytest.approx(45.0 + INSIDE)


def test_answers_without_snap_are_unchanged(api):
    plain = api.post("/route", json={"start": LAND, "destination": FAR_LAND}).json()
    snapped = api.post("/route", json={"start": LAND, "destination": FAR_LAND, "snap": True})
    assert plain == snapped.json()
    assert plain["snapped_start"] is None and plain["snapped_destination"] is None
    step = api.post("/resistance", json={"start": LAND, "destination": FAR_LAND, **STEP}).json()
    assert step["snapped_start"] is None and step["snapped_destination"] is None


@pytest.mark.parametrize("method", ["post", "get"])
def test_resistance_snaps_the_destination_never_the_start(api, method):
    body = {"start": LAND, "destination": SEA, **STEP}
    refused = call(api, method, "resistance", body)
    assert refused.json()["code"] == "endpoint_no_go"
    step = call(api, method, "resistance", {**body, "snap": True}).json()
    same_snap(step["snapped_destination"], SNAPPED_SEA, 15.0 + INSIDE)
    assert step["snapped_start"] is None and 0.0 <= step["resistance"] < 1.0
    assert (step["destination_cell"]["col"], step["destination_cell"]["row"]) == (8, 2)
    # A unit standing in NO-GO cannot move: resistance 1, though its destination snaps.
    stuck = call(
        api,
        method,
        "resistance",
        {**body, "start": SEA, "destination": DEEP_SEA, "snap": True, "snap_max_m": 50},
    ).json()
    assert stuck["resistance"] == 1.0 and stuck["distance_m"] == 0.0
    assert stuck["snapped_start"] is None and stuck["snapped_destination"]["col"] == 8
    # A destination in a pocket the unit cannot enter: the nearest cell outside it.
    body = {**body, "start": FAR_LAND, "destination": POCKET}
    assert call(api, method, "resistance", body).json()["code"] == "no_route"
    step = call(api, method, "resistance", {**body, "snap": True}).json()
    same_snap(step["snapped_destination"], SNAPPED_POCKET, 12.0 + INSIDE)
    # A unit in a pocket: its destination must join the pocket, 57 m away here.
    cut_off = call(
        api, method, "resistance", {**body, "start": POCKET, "destination": LAND, "snap": True}
    )
    assert cut_off.json()["code"] == "no_route" and "snap_max_m 30 m" in cut_off.json()["detail"]


def test_resistance_then_legs_snap_each_way_point(api):
    body = {"start": LAND, "destination": FAR_LAND, "then": [SEA, LAND], **STEP}
    body["time_step_s"] = 10_000.0
    assert api.post("/resistance", json=body).json()["code"] == "endpoint_no_go"
    walk = api.post("/resistance", json={**body, "snap": True}).json()
    assert walk["reached_destination"] and walk["waypoints_passed"] == 3
    assert walk["snapped_destination"] is None  # the echo is the destination's


def test_batch_items_snap_on_their_own(api):
    item = {"start": LAND, "destination": SEA, **STEP}
    out = api.post(
        "/resistance/batch",
        json={"queries": [item, {**item, "snap": True}, {**item, "snap": True, "snap_max_m": 1}]},
    ).json()
    plain, snapped, too_far = out["results"]
    assert plain["ok"] is False and plain["code"] == "endpoint_no_go"
    same_snap(snapped["snapped_destination"], SNAPPED_SEA, 15.0 + INSIDE)
    assert too_far["ok"] is False and too_far["code"] == "no_route"


@pytest.mark.parametrize("method", ["post", "get"])
def test_path_check_detours_snap(api, method):
    body = {"waypoints": [LAND, SEA], "max_speed_mps": 2.0}
    leg = call(api, method, "path/check", body).json()["legs"][0]
    assert leg["detour"] is None and leg["detour_error"]["code"] == "endpoint_no_go"
    leg = call(api, method, "path/check", {**body, "snap": True}).json()["legs"][0]
    # the detour ends where the route snaps to: 1 mm inside the last passable cell
    end = leg["detour"]["waypoints"][-1]
    assert end == pytest.approx(leg["detour"]["snapped_destination"]["point"], abs=1e-9)
    assert end == pytest.approx([xy(9, 2.5)[0] - 0.001, xy(9, 2.5)[1]], abs=1e-9)
    assert leg["detour"]["snapped_destination"]["col"] == 8
    pocket = call(api, method, "path/check", {**body, "waypoints": [FAR_LAND, POCKET]}).json()
    assert pocket["legs"][0]["detour_error"]["code"] == "no_route"
    pocket = call(
        api, method, "path/check", {**body, "waypoints": [FAR_LAND, POCKET], "snap": True}
    ).json()
    same_snap(pocket["legs"][0]["detour"]["snapped_destination"], SNAPPED_POCKET, 12.0 + INSIDE)


@pytest.mark.parametrize("bad", [-1.0, "inf", "nan"])
def test_snap_max_m_must_be_finite_and_not_negative(api, bad):
    out = api.get(
        "/route",
        params={**query({"start": SEA, "destination": LAND}), "snap": "true", "snap_max_m": bad},
    )
    assert out.status_code == 422 and out.json()["code"] == "validation_error"
    if isinstance(bad, float):
        out = api.post("/route", json={"start": SEA, "destination": LAND, "snap_max_m": bad})
        assert out.status_code == 422 and out.json()["code"] == "validation_error"


# -- the snapped cell against a brute-force nearest cell -----------------------------------


def brute_nearest(labels, res, point, region):
    """Plain loops: the cell of ``region`` (None: any passable) nearest ``point``, ties to
    the nearer centre, then the lower row and column."""
    rx, ry = res
    best = None
    rows, cols = labels.shape
    for r in range(rows):
        for c in range(cols):
            ok = labels[r, c] > 0 if region is None else labels[r, c] == region
            if not ok:
                continue
            x0, x1 = X0 + c * rx, X0 + (c + 1) * rx
            y1, y0 = Y0 - r * ry, Y0 - (r + 1) * ry
            dx = max(x0 - point[0], 0.0, point[0] - x1)
            dy = max(y0 - point[1], 0.0, point[1] - y1)
            centre = math.hypot(X0 + (c + 0.5) * rx - point[0], Y0 - (r + 0.5) * ry - point[1])
            key = (math.hypot(dx, dy), centre, r, c)
            if best is None or key < best:
                best = key
    return best


@st.composite
def cases(draw):
    rows, cols = draw(st.integers(2, 14)), draw(st.integers(2, 14))
    bits = draw(st.lists(st.booleans(), min_size=rows * cols, max_size=rows * cols))
    values = np.where(np.array(bits).reshape(rows, cols), 90, 20).astype(np.uint8)
    res = (draw(st.sampled_from([5.0, 10.0, 20.0])), draw(st.sampled_from([5.0, 10.0, 25.0])))
    points = [
        (
            X0 + draw(st.floats(0.0, cols - 1e-6)) * res[0],
            Y0 - draw(st.floats(0.0, rows - 1e-6)) * res[1],
        )
        for _ in range(2)
    ]
    return values, res, points, draw(st.booleans()), draw(st.floats(0.0, 200.0))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("snap-property")


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(cases())
def test_snapped_cell_is_the_nearest_in_the_right_region(folder, case):
    values, res, points, cut, limit = case
    raster = load_raster(write_raster(folder / "r.tif", values, res=res))
    labels = raster.components(cut)
    cells = [tuple(math.floor(v) for v in raster.fractional_cell(*p)[::-1]) for p in points]
    for region in [None, *np.unique(labels[labels > 0])[:3].tolist()]:
        want = brute_nearest(labels, res, points[0], region)
        cell, distance = nearest_cell(raster, labels, points[0], region, limit)
        if want is None or want[0] > limit:
            assert cell is None
            assert distance == pytest.approx(math.inf if want is None else want[0])
        else:
            assert cell == (want[2], want[3]) and distance == pytest.approx(want[0], abs=1e-9)
    ends = Endpoints(cells[0], cells[1], points[0], points[1])
    options = RouteOptions(corner_cutting=cut, snap=True, snap_max_m=limit)
    try:
        moved, snapped = snap_ends(raster, ends, options)
    except NoRoute:
        return
    ls, ld = labels[moved.start], labels[moved.dest]
    assert ls > 0 and ls == ld
    for before, after, echo, point in (
        (ends.start, moved.start, snapped.start, points[0]),
        (ends.dest, moved.dest, snapped.destination, points[1]),
    ):
        if echo is None:
            assert after == before
            continue
        assert echo["distance_m"] <= limit + 2 * INSIDE
        want = brute_nearest(labels, res, point, int(labels[after]))
        assert after == (want[2], want[3])
        col_f, row_f = raster.fractional_cell(*echo["point"])
        assert (math.floor(row_f), math.floor(col_f)) == after  # the point used is inside


def test_a_raster_read_window_by_window_snaps_out_of_no_go(tmp_path):
    from service.ops.options import Limits
    from service.ops.route import route
    from service.raster.files import open_raster

    path = write_raster(tmp_path / "field.tif", field())
    lazy = open_raster(path, lazy_min_cells=10)
    assert lazy.storage == "lazy"
    memory = load_raster(path)
    options = RouteOptions(snap=True)
    got = route(lazy, SEA, LAND, options, Limits())
    want = route(memory, SEA, LAND, options, Limits())
    assert got["snapped_start"] == want["snapped_start"]
    assert got["cost_m"] == pytest.approx(want["cost_m"])
    with pytest.raises(NoRoute):  # no regions there: a pocket is not left
        route(lazy, FAR_LAND, POCKET, options, Limits())


def test_the_readme_example(default_server):
    out = httpx.get(
        default_server.url + "/rasters/goteborg/route",
        params={
            "start": "314575,6405775",
            "destination": "309150,6401000",
            "snap": "true",
            "max_speed_mps": 4,
        },
    ).json()
    assert out["cost_m"] == pytest.approx(7453.83, abs=0.01)
    assert out["travel_time_s"] == pytest.approx(1863.46, abs=0.01)
    assert out["snapped_start"] is None
    assert out["snapped_destination"] == {
        "point": [309250.001, 6401000.001],
        "distance_m": pytest.approx(100.001, abs=1e-6),
        "col": 1044,
        "row": 695,
    }
