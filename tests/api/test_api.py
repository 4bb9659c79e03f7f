"""API tests against a real uvicorn: status and body of every endpoint and error."""

from __future__ import annotations

import math

import httpx
import numpy as np
import pytest
import rasterio
from conftest import ORIGIN, served_folder
from rasterio.warp import transform as warp

import service
from service.engine.line import straight_line_cells

X0, Y0 = ORIGIN
NAMES = ["corridor", "diagonal", "oblong", "tagged", "walled"]
#: (bounds, resolution, shape, max_cost, no-go cells) of each served raster, by hand.
META = {
    "corridor": ([X0, Y0 - 100, X0 + 120, Y0], [10.0, 10.0], [10, 12], 90, 9),
    "diagonal": ([X0, Y0 - 60, X0 + 60, Y0], [10.0, 10.0], [6, 6], 90, 6),
    "oblong": ([X0, Y0 - 80, X0 + 60, Y0], [10.0, 20.0], [4, 6], 90, 0),
    "tagged": ([X0, Y0 - 50, X0 + 50, Y0], [10.0, 10.0], [5, 5], 200, 1),
    "walled": ([X0, Y0 - 80, X0 + 80, Y0], [10.0, 10.0], [8, 8], 90, 8),
}
STEP = {"time_step_s": 100, "max_speed_mps": 1}


# -- helpers -------------------------------------------------------------------------


def centre(col, row, res=(10.0, 10.0)):
    return [X0 + (col + 0.5) * res[0], Y0 - (row + 0.5) * res[1]]


def to_cell(xy, res=(10.0, 10.0)):
    return (math.floor((Y0 - xy[1]) / res[1]), math.floor((xy[0] - X0) / res[0]))


def query(body: dict) -> dict:
    """A JSON body as GET query parameters."""

    def text(v):
        if isinstance(v, list | tuple):
            return ",".join(str(p) for p in v)
        return str(v).lower() if isinstance(v, bool) else str(v)

    return {k: text(v) for k, v in body.items()}


def post(api, raster, endpoint, **body):
    return api.post(f"/rasters/{raster}/{endpoint}", json=body)


def ok(resp: httpx.Response) -> dict:
    assert resp.status_code == 200, resp.text
    assert resp.headers["content-type"].startswith("application/json")
    return resp.json()


def error(resp: httpx.Response, status: int, code: str, *needles: str) -> str:
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"detail", "code"}, body
    assert body["code"] == code, body
    assert isinstance(body["detail"], str) and body["detail"].strip()
    assert "Traceback" not in resp.text and 'File "' not in resp.text
    for needle in needles:
        assert needle in body["detail"], (needle, body["detail"])
    return body["detail"]


def pix(start, dest, **extra):
    return {"start": start, "destination": dest, "crs": "pixel", **extra}


def for_(endpoint: str, req: dict) -> dict:
    """``req`` plus the time step and speed that /resistance requires."""
    return {**req, **STEP} if endpoint == "resistance" else req


@pytest.fixture(scope="module")
def no_go(tmp_path_factory) -> dict[str, np.ndarray]:
    """NO-GO masks read with rasterio from the very files the server is given."""
    folder = served_folder(tmp_path_factory.mktemp("copy"))
    masks = {}
    for name in NAMES:
        with rasterio.open(folder / f"{name}.tif") as src:
            max_cost = int(src.tags().get("COSTRASTERKIT_MAX_COST", 90))
            masks[name] = src.read(1) >= max_cost
    return masks


def squeezes(cells: np.ndarray, mask: np.ndarray) -> list[int]:
    """Steps of a cell path that slip diagonally between two NO-GO cells."""
    return [
        i
        for i, (a, b) in enumerate(zip(cells[:-1], cells[1:], strict=True))
        if a[0] != b[0] and a[1] != b[1] and mask[b[0], a[1]] and mask[a[0], b[1]]
    ]


# -- service and rasters -------------------------------------------------------------


def test_healthz(api, default_server):
    body = ok(api.get("/healthz"))
    assert body["status"] == "ok" and body["version"] == service.__version__
    assert body["rasters"] == NAMES
    assert (body["gdal"], body["rasterio"]) == (rasterio.__gdal_version__, rasterio.__version__)
    names = ok(httpx.get(f"{default_server.url}/healthz"))["rasters"]
    assert "goteborg" in names and "goteborg-infantry" in names and "helsinki" in names


def check_meta(body: dict, name: str) -> None:
    bounds, res, shape, max_cost, cells = META[name]
    assert body["name"] == name and body["crs"] == "EPSG:3006"
    assert body["bounds"] == bounds and body["resolution"] == res
    assert body["shape"] == shape and [body["height"], body["width"]] == shape
    assert body["max_cost"] == max_cost
    assert body["no_go_share"] == pytest.approx(cells / (shape[0] * shape[1]), abs=1e-12)
    assert body["source"] == f"{name}.tif"


def test_list_rasters(api):
    body = ok(api.get("/rasters"))
    assert [r["name"] for r in body] == NAMES
    for item in body:
        check_meta(item, item["name"])
    assert {r["dtype"] for r in body} == {"uint8", "uint16"}


@pytest.mark.parametrize("name", NAMES)
def test_one_raster(api, name):
    check_meta(ok(api.get(f"/rasters/{name}")), name)


@pytest.mark.parametrize(
    "name",
    [
        "nope",
        "goteborg",
        "goteborg.tif",
        "%2E%2E",
        "Corridor",
        "..%2Fetc",
        "..%2F..%2Fetc%2Fpasswd",
    ],
)
def test_unknown_raster(api, name):
    shown = name.replace("%2E", ".").replace("%2F", "/")
    error(api.get(f"/rasters/{name}"), 404, "raster_not_found", repr(shown), "corridor")


@pytest.mark.parametrize("endpoint", ["resistance", "route", "waypoints", "line"])
def test_unknown_raster_in_queries(api, endpoint):
    body = for_(endpoint, pix([0, 0], [1, 1]))
    error(post(api, "nope", endpoint, **body), 404, "raster_not_found", "'nope'")
    error(api.get(f"/rasters/nope/{endpoint}", params=query(body)), 404, "raster_not_found")


# -- route, way points, line: hand-checked numbers ------------------------------------


@pytest.mark.parametrize(
    "raster, start, dest, res, length, cost",
    [
        ("corridor", [0, 5], [7, 5], (10, 10), 70, 70),  # cheap row, cost 0
        ("corridor", [0, 5], [11, 5], (10, 10), 110, 110),  # through the gap in the wall
        ("oblong", [0, 0], [0, 3], (10, 20), 60, 90),  # r = 1/3; rows 20 m apart
        ("oblong", [0, 0], [5, 0], (10, 20), 50, 75),  # columns 10 m apart
        ("tagged", [1, 1], [4, 1], (10, 10), 30, 60),  # 100 of max_cost 200: r = 0.5
    ],
)
def test_route_numbers(api, raster, start, dest, res, length, cost):
    body = ok(post(api, raster, "route", **pix(start, dest, max_speed_mps=2.5)))
    assert body["length_m"] == pytest.approx(length, rel=1e-12)
    assert body["cost_m"] == pytest.approx(cost, rel=1e-12)
    assert body["mean_resistance"] == pytest.approx(1 - length / cost, abs=1e-12)
    assert body["travel_time_s"] == pytest.approx(cost / 2.5, rel=1e-12)
    steps = max(abs(dest[0] - start[0]), abs(dest[1] - start[1]))
    assert body["cell_count"] == steps + 1 and len(body["path"]) == steps + 1
    assert body["path"][0] == centre(*start, res) and body["path"][-1] == centre(*dest, res)
    for a, b in zip(body["path"], body["path"][1:], strict=False):
        assert {abs(b[0] - a[0]), abs(b[1] - a[1])} <= {0.0, res[0], res[1]}
    for key, cell in (("start_cell", start), ("destination_cell", dest)):
        echo = body[key]
        assert [echo["col"], echo["row"]] == cell and [echo["x"], echo["y"]] == centre(*cell, res)
    assert body["raster"] == raster and body["crs"] == "EPSG:3006"
    assert body["corner_cutting"] is False


def test_line_numbers(api):
    body = ok(post(api, "corridor", "line", **pix([0, 0], [11, 9])))
    cells = straight_line_cells((0, 0), (9, 11))
    assert body["cells"] == cells[:, ::-1].tolist() and body["cell_count"] == len(cells)
    assert body["passable"] is False
    first = body["first_no_go"]
    assert (first["col"], first["row"], first["resistance"]) == (8, 7, 1.0)
    assert body["resistance"][0] == pytest.approx(60 / 90) and 0.0 in body["resistance"]
    steps = np.diff(cells, axis=0)
    assert body["length_m"] == pytest.approx(10 * np.hypot(*steps.T).sum(), rel=1e-12)


def test_route_diagonal_chain_needs_corner_cutting(api):
    req = pix([0, 0], [5, 5])
    error(post(api, "diagonal", "route", **req), 422, "no_route", "'diagonal'")
    body = ok(post(api, "diagonal", "route", **req, corner_cutting=True))
    assert body["corner_cutting"] is True and body["cell_count"] == 6
    assert body["travel_time_s"] is None  # no speed given
    assert body["cost_m"] == pytest.approx(50 * math.sqrt(2), rel=1e-12)
    assert body["path"] == [centre(i, i) for i in range(6)]


@pytest.mark.parametrize(
    "raster, start, dest, epsilon, extra",
    [
        ("corridor", [0, 0], [11, 9], None, {}),
        ("corridor", [0, 0], [11, 9], 1000, {}),  # one leg would cross the wall: must split
        ("corridor", [11, 0], [0, 9], 0, {}),
        ("walled", [0, 0], [3, 7], 1000, {}),
        ("diagonal", [0, 0], [5, 5], 1000, {"corner_cutting": True}),
    ],
)
def test_waypoints_never_cross_no_go(api, no_go, raster, start, dest, epsilon, extra):
    req = pix(start, dest, **extra, **({} if epsilon is None else {"epsilon_m": epsilon}))
    body = ok(post(api, raster, "waypoints", **req))
    assert body["epsilon_m"] == (12.5 if epsilon is None else epsilon)
    points = body["waypoints"]
    assert points[0] == centre(*start) and points[-1] == centre(*dest)
    mask = no_go[raster]
    for a, b in zip(points, points[1:], strict=False):
        leg = straight_line_cells(to_cell(a), to_cell(b))
        assert not mask[leg[:, 0], leg[:, 1]].any(), (a, b)
        assert extra.get("corner_cutting") or not squeezes(leg, mask), (a, b)
    assert len(points) >= 3 if raster == "corridor" else len(points) == 2


@pytest.mark.parametrize("endpoint", ["route", "waypoints"])
def test_geojson(api, endpoint):
    req = pix([0, 0], [11, 9], max_speed_mps=3)
    plain = ok(post(api, "corridor", endpoint, **req))
    feature = ok(post(api, "corridor", endpoint, **req, format="geojson"))
    assert feature["type"] == "Feature" and feature["geometry"]["type"] == "LineString"
    xy = np.array(plain.pop("path" if endpoint == "route" else "waypoints"))
    lon, lat = warp("EPSG:3006", "EPSG:4326", xy[:, 0].tolist(), xy[:, 1].tolist())
    coords = np.array(feature["geometry"]["coordinates"])
    np.testing.assert_allclose(coords, np.column_stack((lon, lat)), rtol=0, atol=1e-9)
    assert 16 < coords[:, 0].min() and coords[:, 1].max() < 61  # lon first, then lat
    assert feature["properties"] == plain


# -- coordinates ---------------------------------------------------------------------


def lonlat(col, row):
    lon, lat = warp("EPSG:3006", "EPSG:4326", *([v] for v in centre(col, row)))
    return [lon[0], lat[0]]


def in_form(form: str, col: int, row: int) -> tuple[list[float], str | None]:
    return {
        "map": (centre(col, row), None),
        "pixel": ([col, row], "pixel"),
        "pixel-fraction": ([col + 0.9, row + 0.1], "pixel"),
        "lonlat": (lonlat(col, row), "EPSG:4326"),
    }[form]


@pytest.mark.parametrize("cell", [(0, 0), (3, 5), (11, 9), (8, 5)])
@pytest.mark.parametrize("form", ["map", "pixel", "pixel-fraction", "lonlat"])
def test_crs_forms_land_in_the_same_cell(api, cell, form):
    start, crs = in_form(form, *cell)
    dest, _ = in_form(form, 1, 1)
    req = {"start": start, "destination": dest, **({"crs": crs} if crs else {})}
    body = ok(post(api, "corridor", "line", **req))
    for key, (col, row) in (("start_cell", cell), ("destination_cell", (1, 1))):
        echo = body[key]
        assert (echo["col"], echo["row"]) == (col, row)
        assert [echo["x"], echo["y"]] == centre(col, row)
    assert body["crs"] == "EPSG:3006"


# -- GET and POST agree --------------------------------------------------------------


@pytest.mark.parametrize(
    "raster, endpoint, body",
    [
        ("corridor", "resistance", pix([0, 4], [11, 5], time_step_s=17, max_speed_mps=1)),
        ("walled", "resistance", pix([0, 3], [7, 3], path="straight", **STEP)),
        (
            "diagonal",
            "resistance",
            pix([0, 0], [5, 5], path="straight", corner_cutting=True, **STEP),
        ),
        ("oblong", "route", pix([0, 0], [5, 3], max_speed_mps=3)),
        ("corridor", "route", pix([0, 0], [11, 9], format="geojson")),
        ("diagonal", "waypoints", pix([0, 0], [5, 5], epsilon_m=5, corner_cutting=True)),
        (
            "corridor",
            "waypoints",
            {"start": centre(0, 0), "destination": centre(11, 9), "format": "geojson"},
        ),
        (
            "corridor",
            "line",
            {"start": lonlat(0, 0), "destination": lonlat(11, 9), "crs": "EPSG:4326"},
        ),
    ],
)
def test_get_equals_post(api, raster, endpoint, body):
    posted = ok(post(api, raster, endpoint, **body))
    assert ok(api.get(f"/rasters/{raster}/{endpoint}", params=query(body))) == posted


# -- resistance semantics -------------------------------------------------------------


def walk(api, raster, start, dest, **extra) -> dict:
    body = ok(post(api, raster, "resistance", **pix(start, dest, **{**STEP, **extra})))
    vmax = extra.get("max_speed_mps", STEP["max_speed_mps"])
    assert body["speed_factor"] == pytest.approx(body["mean_speed_mps"] / vmax, abs=1e-12)
    assert body["resistance"] == pytest.approx(1 - body["speed_factor"], abs=1e-12)
    assert 0 <= body["speed_factor"] <= 1 and body["path"] == extra.get("path", "least_cost")
    return body


D = 25 * math.sqrt(2)
ST = {"path": "straight"}
WALKS = {  # raster, start, dest, extra -> distance, time_s, resistance, position, reached
    # 5 m at slowness 3 (15 s), then 2 m at slowness 1 (2 s): 7 m in 17 s
    "partial": (
        "corridor",
        [0, 4],
        [0, 5],
        {"time_step_s": 17},
        7,
        17,
        10 / 17,
        [X0 + 5, Y0 - 52],
        False,
    ),
    "partial-straight": (
        "corridor",
        [0, 4],
        [0, 5],
        {"time_step_s": 17, **ST},
        7,
        17,
        10 / 17,
        [X0 + 5, Y0 - 52],
        False,
    ),
    "runs-out-on-go": (
        "corridor",
        [0, 5],
        [7, 5],
        {"time_step_s": 10, "max_speed_mps": 2},
        20,
        10,
        0,
        centre(2, 5),
        False,
    ),
    "early-go": ("corridor", [0, 5], [3, 5], {}, 30, 30, 0, centre(3, 5), True),
    "early-r1/9": ("walled", [0, 0], [0, 3], {}, 30, 33.75, 1 / 9, centre(0, 3), True),
    "same-cell": ("corridor", [0, 0], [0, 0], {}, 0, 0, 2 / 3, centre(0, 0), True),
    "same-cell-tagged": ("tagged", [2, 2], [2, 2], {}, 0, 0, 0.5, centre(2, 2), True),
    "same-cell-go": ("corridor", [3, 5], [3, 5], ST, 0, 0, 0, centre(3, 5), True),
    # A unit stopped by NO-GO stands 1 mm short of the edge, inside its last passable cell.
    "wall": ("walled", [0, 3], [7, 3], ST, 34.999, 100, 0.65001, [X0 + 39.999, Y0 - 35], False),
    "start-no-go": ("corridor", [8, 0], [7, 5], {}, 0, 100, 1, centre(8, 0), False),
    "start-no-go-straight": ("corridor", [8, 0], [7, 5], ST, 0, 100, 1, centre(8, 0), False),
    "squeeze": (
        "diagonal",
        [0, 0],
        [5, 5],
        ST,
        D - 0.001,
        100,
        1 - (D - 0.001) / 100,
        [X0 + 30 - 0.001 / 2**0.5, Y0 - 30 + 0.001 / 2**0.5],
        False,
    ),
    "squeeze-cut": (
        "diagonal",
        [0, 0],
        [5, 5],
        {**ST, "corner_cutting": True},
        2 * D,
        2 * D,
        0,
        centre(5, 5),
        True,
    ),
}
BLOCKED = {
    "wall": ((4, 3), "no_go_cell"),
    "start-no-go": ((8, 0), "no_go_cell"),
    "start-no-go-straight": ((8, 0), "no_go_cell"),
    "squeeze": ((3, 3), "diagonal_squeeze"),
}


@pytest.mark.parametrize("case", WALKS)
def test_resistance_walk(api, case):
    raster, start, dest, extra, distance, time_s, resistance, position, reached = WALKS[case]
    body = walk(api, raster, start, dest, **extra)
    assert body["distance_m"] == pytest.approx(distance, abs=1e-9)
    assert body["time_s"] == pytest.approx(time_s, abs=1e-9)
    assert body["resistance"] == pytest.approx(resistance, abs=1e-12)
    assert body["position"] == pytest.approx(position, abs=1e-6)
    assert body["reached_destination"] is reached
    cell, reason = BLOCKED.get(case, (None, None))
    assert body["blocked"] is (cell is not None) and body["blocked_reason"] == reason
    at = body["blocked_at"]
    assert (None if at is None else (at["col"], at["row"])) == cell
    if at is not None:  # the cell it could not enter: NO-GO, or the far side of a squeeze
        assert [at["x"], at["y"]] == centre(*cell)
        assert at["resistance"] == (1.0 if reason == "no_go_cell" else 0.0)
    assert [body["start_cell"]["col"], body["start_cell"]["row"]] == start


def test_straight_line_really_squeezes_through_the_chain(no_go):
    cells = straight_line_cells((0, 0), (5, 5))
    assert not no_go["diagonal"][cells[:, 0], cells[:, 1]].any()
    assert squeezes(cells, no_go["diagonal"]) == [2]  # (2,2) -> (3,3) between two NO-GO


# -- errors ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "req, needles",
    [
        (
            {"start": [0, 5], "destination": centre(1, 1)},
            ["start [0, 5]", "'corridor'", "[600000, 6699900, 600120, 6700000]"],
        ),
        (
            {"start": centre(1, 1), "destination": [X0 + 120.5, Y0 - 50]},
            ["destination [600120.5, 6699950]", "bounds [600000, 6699900, 600120, 6700000]"],
        ),
        (pix([0, 5], [12, 5]), ["destination pixel [12, 5]", "columns 0..11, rows 0..9"]),
        (pix([-0.5, 5], [1, 5]), ["start pixel [-0.5, 5]"]),
        (
            {"start": [11.97, 57.7], "destination": [11.97, 57.7], "crs": "EPSG:4326"},
            ["start [11.97, 57.7] (EPSG:4326", "bounds [600000"],
        ),
    ],
)
@pytest.mark.parametrize("endpoint", ["route", "line", "resistance"])
def test_point_outside_raster(api, endpoint, req, needles):
    resp = post(api, "corridor", endpoint, **for_(endpoint, req))
    error(resp, 422, "point_outside_raster", *needles)


@pytest.mark.parametrize("start", [[16.8, 95.0], [200.0, 10.0], [0.0, -91.0]])
def test_invalid_latitude_is_outside_not_500(api, start):
    req = {"start": start, "destination": lonlat(1, 1), "crs": "EPSG:4326"}
    error(post(api, "corridor", "line", **req), 422, "point_outside_raster", "start")
    # The keep-alive connection survives the refusal.
    assert api.get("/healthz").status_code == 200


@pytest.mark.parametrize(
    "endpoint, which",
    [
        ("route", "start"),
        ("route", "destination"),
        ("waypoints", "start"),
        ("waypoints", "destination"),
        ("resistance", "destination"),  # least-cost path only
    ],
)
def test_endpoint_no_go(api, endpoint, which):
    ends = {"start": [0, 5], "destination": [7, 5], which: [8, 0]}
    req = for_(endpoint, pix(ends["start"], ends["destination"]))
    error(
        post(api, "corridor", endpoint, **req),
        422,
        "endpoint_no_go",
        f"{which} lies in NO-GO cell [col 8, row 0]",
        "'corridor'",
    )


@pytest.mark.parametrize("endpoint", ["route", "waypoints", "resistance"])
def test_no_route_through_a_full_wall(api, endpoint):
    error(
        post(api, "walled", endpoint, **for_(endpoint, pix([1, 2], [6, 5]))),
        422,
        "no_route",
        "'walled'",
        "separated by NO-GO",
    )


GOOD = pix([0, 5], [7, 5], **STEP)
JSON = {"content-type": "application/json"}


def raw(text: str) -> dict:
    return {"content": text.encode(), "headers": JSON}


@pytest.mark.parametrize(
    "endpoint, kwargs, needle",
    [
        ("route", raw('{"start": [NaN, 5], "destination": [7, 5]}'), "start.0"),
        ("route", raw('{"start": [0, 5], "destination": [Infinity, 5]}'), "destination.0"),
        (
            "resistance",
            raw('{"start": [0, 5], "destination": [7, 5], "time_step_s": NaN, "max_speed_mps": 1}'),
            "time_step_s",
        ),
        ("resistance", {"json": {**GOOD, "max_speed_mps": -1}}, "max_speed_mps"),
        ("resistance", {"json": {**GOOD, "max_speed_mps": 0}}, "max_speed_mps"),
        ("route", {"json": {**pix([0, 5], [7, 5]), "max_speed_mps": 0}}, "max_speed_mps"),
        ("resistance", {"json": {**GOOD, "time_step_s": 0}}, "time_step_s"),
        ("resistance", {"json": {**GOOD, "time_step_s": -5}}, "time_step_s"),
        ("resistance", {"json": {**GOOD, "path": "curvy"}}, "'curvy'"),
        ("route", {"json": pix([0, 5], [7, 5]) | {"crs": "EPSG:99999"}}, "'EPSG:99999'"),
        ("line", {"json": pix([0, 5], [7, 5]) | {"crs": "EPSG:99999"}}, "'EPSG:99999'"),
        ("line", {"json": pix([0, 5], [7, 5]) | {"crs": "foo"}}, "'foo'"),
        ("line", {"json": pix([0, 5, 1], [7, 5])}, "start"),
        ("line", {"json": pix(["a", "b"], [7, 5])}, "'a'"),
        ("line", {"json": {"start": [0, 5], "crs": "pixel"}}, "destination: Field required"),
        ("line", {"json": pix([0, 5], [7, 5]) | {"bogus": 1}}, "bogus"),
        ("waypoints", {"json": pix([0, 5], [7, 5]) | {"epsilon_m": -1}}, "epsilon_m"),
        ("route", raw("this is not json"), "JSON"),
        ("route", raw(""), "required"),
        ("route", {"content": b"plain text"}, "request"),
        ("line", {"params": {"start": "abc", "destination": "7,5"}}, "'abc'"),
        ("line", {"params": {"start": "1,2,3", "destination": "7,5"}}, "start"),
        ("line", {"params": {"start": "nan,5", "destination": "7,5"}}, "finite"),
        ("line", {"params": {"destination": "7,5"}}, "start: Field required"),
        ("line", {"params": {"start": "0,5", "destination": "7,5", "crs": "foo"}}, "'foo'"),
        ("resistance", {"params": query(GOOD) | {"max_speed_mps": "0"}}, "max_speed_mps"),
        ("resistance", {"params": query(GOOD) | {"time_step_s": "-1"}}, "time_step_s"),
        ("resistance", {"params": query(GOOD) | {"path": "curvy"}}, "'curvy'"),
        ("route", {"params": {"start": "0,5", "destination": "7,5", "format": "xml"}}, "'xml'"),
    ],
)
def test_validation_error(api, endpoint, kwargs, needle):
    method = "GET" if "params" in kwargs else "POST"
    resp = api.request(method, f"/rasters/corridor/{endpoint}", **kwargs)
    error(resp, 422, "validation_error", needle)


def test_unknown_path_and_wrong_method(api):
    error(api.get("/nope"), 404, "not_found", "/nope")
    error(api.get("/rasters/corridor/teleport"), 404, "not_found")
    resp = api.delete("/rasters/corridor")
    error(resp, 405, "method_not_allowed")
    assert resp.headers["allow"] == "GET"
    error(api.put("/rasters/corridor/route", json=GOOD), 405, "method_not_allowed")


# -- the OpenAPI document's examples work on goteborg ---------------------------------


@pytest.fixture(scope="module")
def gbg(default_server):
    with httpx.Client(base_url=default_server.url, timeout=30) as client:
        client.doc = ok(client.get("/openapi.json"))
        yield client


def sensible(endpoint: str, body: dict) -> None:
    assert body["raster"] == "goteborg" and body["crs"] == "EPSG:3006"
    if endpoint == "resistance":
        assert 0 <= body["resistance"] < 1 and body["distance_m"] > 0 and body["time_s"] > 0
    elif endpoint == "line":
        assert body["cell_count"] > 100 and len(body["cells"]) == body["cell_count"]
    else:
        assert body["cost_m"] >= body["length_m"] > 5000
        points = body["path" if endpoint == "route" else "waypoints"]
        assert 2 <= len(points) <= body["cell_count"]


@pytest.mark.parametrize(
    "schema, endpoint",
    [
        ("ResistanceRequest", "resistance"),
        ("RouteRequest", "route"),
        ("WaypointsRequest", "waypoints"),
        ("LineRequest", "line"),
    ],
)
def test_openapi_body_examples_work(gbg, schema, endpoint):
    for example in gbg.doc["components"]["schemas"][schema]["examples"]:
        sensible(endpoint, ok(gbg.post(f"/rasters/goteborg/{endpoint}", json=example)))


@pytest.mark.parametrize("endpoint", ["resistance", "route", "waypoints", "line"])
def test_openapi_query_examples_work(gbg, endpoint):
    op = gbg.doc["paths"]["/rasters/{name}/" + endpoint]["get"]
    given = {
        p["name"]: (p["in"], p["schema"]["examples"][0])
        for p in op["parameters"]
        if p.get("schema", {}).get("examples")
    }
    assert {n for n, (where, _) in given.items() if where == "query"} >= {"start", "destination"}
    params = {n: str(v) for n, (where, v) in given.items() if where == "query"}
    sensible(endpoint, ok(gbg.get(f"/rasters/{given['name'][1]}/{endpoint}", params=params)))


def test_docs_page(gbg):
    resp = gbg.get("/docs")
    assert resp.status_code == 200 and resp.headers["content-type"].startswith("text/html")
    assert "swagger" in resp.text.lower() and "/openapi.json" in resp.text


def test_unknown_query_parameter_is_refused(api):
    params = {"start": "0,5", "destination": "7,5", "crs": "pixel", "bogus": "1"}
    error(api.get("/rasters/corridor/line", params=params), 422, "validation_error", "bogus")
    error(api.get("/rasters", params={"x": "1"}), 422, "validation_error", "'x'"[1:2])


def test_head_healthz_for_load_balancers(api):
    assert api.head("/healthz").status_code == 200


def test_method_not_allowed_names_the_allowed_ones(api):
    error(api.delete("/rasters/corridor/route"), 405, "method_not_allowed", "DELETE", "POST")


def test_invalid_json_says_where(api):
    resp = api.post(
        "/rasters/corridor/route",
        content=b'{"start": [0, 0],',
        headers={"content-type": "application/json"},
    )
    error(resp, 422, "validation_error", "not valid JSON", "character")


@pytest.mark.parametrize("speed", [1e-308, 0.0009, 1000.1])
def test_speed_out_of_range(api, speed):
    req = for_("route", pix([0, 5], [7, 5])) | {"max_speed_mps": speed}
    error(post(api, "corridor", "route", **req), 422, "validation_error", "max_speed_mps")
