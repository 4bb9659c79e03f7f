"""PNG endpoints against a real uvicorn: preview.png and format=png on route / way points."""

from __future__ import annotations

import io
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from PIL import Image

from service.render import draw, ramp
from tests.conftest import ORIGIN, Server

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
START, DESTINATION = [314575.0, 6405775.0], [319575.0, 6395775.0]
SEA = [290000.0, 6378525.0]


@pytest.fixture
def gbg(default_server: Server) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=default_server.url, timeout=60) as client:
        yield client


def picture(response: httpx.Response) -> Image.Image:
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "image/png"
    assert response.content.startswith(PNG_SIGNATURE)
    return Image.open(io.BytesIO(response.content))


def error(response: httpx.Response, status: int, code: str) -> str:
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == "application/json"
    body = response.json()
    assert body["code"] == code and set(body) == {"detail", "code"}
    return body["detail"]


def test_preview_of_the_default_raster(gbg):
    r = gbg.get("/rasters/goteborg/preview.png")
    image = picture(r)
    assert image.size == (588, 1024)  # 65.7 km x 114.5 km, longer side 1024
    assert r.headers["x-bbox"] == "257050,6321300,322750,6435800"
    assert r.headers["x-crs"] == "EPSG:3006"
    assert r.headers["cache-control"] == "public, max-age=600"
    assert r.headers["etag"].startswith('"') and len(r.headers["etag"]) == 34


def test_preview_width_sets_the_size(gbg):
    image = picture(gbg.get("/rasters/goteborg/preview.png", params={"width": 300}))
    assert image.size == (300, round(300 * 114500 / 65700))


@pytest.mark.parametrize(
    ("width", "message"),
    [
        (0, "greater than or equal to 1"),
        (4097, "less than or equal to 4096"),
        (4096, "7138 px high, more than the limit of 4096; ask for width <= 2350"),
        ("wide", "valid integer"),
    ],
)
def test_preview_width_limits(gbg, width, message):
    detail = error(
        gbg.get("/rasters/goteborg/preview.png", params={"width": width}), 422, "validation_error"
    )
    assert message in detail and "width" in detail


def test_preview_largest_picture_is_served(gbg):
    image = picture(gbg.get("/rasters/goteborg/preview.png", params={"width": 2350}))
    assert image.size == (2350, 4096)


@pytest.mark.parametrize(
    ("bbox", "status", "code", "message"),
    [
        (
            "0,0,1,1",
            422,
            "point_outside_raster",
            "bbox [0, 0, 1, 1] does not intersect raster 'goteborg' bounds "
            "[257050, 6321300, 322750",
        ),
        ("322750,6321300,330000,6435800", 422, "point_outside_raster", "does not intersect"),
        ("1,2,3", 422, "validation_error", "four finite numbers"),
        ("300000,6400000,300000,6410000", 422, "validation_error", "minx < maxx"),
        ("a,b,c,d", 422, "validation_error", "four finite numbers"),
        ("300000,6400000,nan,6410000", 422, "validation_error", "four finite numbers"),
    ],
)
def test_preview_bbox_errors(gbg, bbox, status, code, message):
    r = gbg.get("/rasters/goteborg/preview.png", params={"bbox": bbox})
    assert message in error(r, status, code)


def test_preview_bbox_crops_and_is_transparent_outside(gbg):
    # the east half of the view lies beyond the raster's east edge (x = 322750)
    r = gbg.get(
        "/rasters/goteborg/preview.png",
        params={"bbox": "317750,6400000,327750,6410000", "width": 200, "legend": "false"},
    )
    image = picture(r).convert("RGBA")
    assert image.size == (200, 200)
    alpha = np.asarray(image)[:, :, 3]
    assert (alpha[:, 101:] == 0).all() and (alpha[:, :99] == 255).all()
    assert r.headers["x-bbox"] == "317750,6400000,327750,6410000"


def test_preview_colours_of_each_cell(api):
    # corridor: cost 60 field, a GO row 5, a NO-GO wall in column 8 with a gap in row 5
    image = picture(
        api.get("/rasters/corridor/preview.png", params={"width": 12, "legend": "false"})
    ).convert("RGB")
    pixels = np.asarray(image)
    assert image.size == (12, 10)
    assert tuple(pixels[5, 0]) == ramp.GO_RGB and tuple(pixels[5, 8]) == ramp.GO_RGB
    assert tuple(pixels[0, 8]) == ramp.NO_GO_RGB
    assert tuple(pixels[0, 0]) == ramp.shade_rgb(60 / 90)


def test_preview_scaled_down_keeps_the_wall(api):
    image = picture(
        api.get("/rasters/walled/preview.png", params={"width": 3, "legend": "false"})
    ).convert("RGB")
    pixels = np.asarray(image)
    walls = [x for x in range(3) if all(tuple(p) == ramp.NO_GO_RGB for p in pixels[:, x])]
    assert walls == [1]  # 8 cells wide, wall in column 4: the middle pixel covers 2..4


def test_preview_bbox_in_the_raster_crs(api):
    # the cheap row of 'corridor' is y = 6700000 - 55 (row 5); a 20 m high strip around it
    bbox = f"{ORIGIN[0]},{ORIGIN[1] - 60},{ORIGIN[0] + 120},{ORIGIN[1] - 50}"
    image = picture(
        api.get(
            "/rasters/corridor/preview.png", params={"bbox": bbox, "width": 120, "legend": "false"}
        )
    )
    assert image.size == (120, 10)
    assert {tuple(p) for p in np.asarray(image.convert("RGB")).reshape(-1, 3)} == {ramp.GO_RGB}


def test_preview_caching(gbg):
    url = "/rasters/goteborg/preview.png"
    first = gbg.get(url, params={"width": 100})
    tag = first.headers["etag"]
    again = gbg.get(url, params={"width": 100}, headers={"If-None-Match": tag})
    assert again.status_code == 304 and again.content == b""
    assert again.headers["etag"] == tag and again.headers["cache-control"] == "public, max-age=600"
    weak = gbg.get(url, params={"width": 100}, headers={"If-None-Match": f'"x", W/{tag}'})
    assert weak.status_code == 304
    stale = gbg.get(url, params={"width": 100}, headers={"If-None-Match": '"stale"'})
    assert stale.status_code == 200 and stale.content == first.content
    other = gbg.get(url, params={"width": 101})
    assert other.headers["etag"] != tag
    no_legend = gbg.get(url, params={"width": 100, "legend": "false"})
    assert no_legend.headers["etag"] != tag


def test_preview_refuses_unknown_query_parameters(gbg):
    detail = error(
        gbg.get("/rasters/goteborg/preview.png", params={"height": 100}), 422, "validation_error"
    )
    assert "unknown query parameter(s) height" in detail and "width" in detail


def test_preview_of_an_unknown_raster(api):
    assert "no raster named 'nope'" in error(
        api.get("/rasters/nope/preview.png"), 404, "raster_not_found"
    )


def route_pixel_colours(image: Image.Image, bbox: str, xy) -> list[tuple[int, int, int]]:
    minx, miny, maxx, maxy = (float(v) for v in bbox.split(","))
    rgb = image.convert("RGB")
    out = []
    for x, y in xy:
        px = (x - minx) / (maxx - minx) * rgb.width
        py = (maxy - y) / (maxy - miny) * rgb.height
        out.append(rgb.getpixel((min(int(px), rgb.width - 1), min(int(py), rgb.height - 1))))
    return out


def test_route_png_post_and_get(gbg):
    body = {"start": START, "destination": DESTINATION, "max_speed_mps": 4, "format": "png"}
    posted = gbg.post("/rasters/goteborg/route", json=body)
    image = picture(posted)
    assert max(image.size) == 1024
    got = gbg.get(
        "/rasters/goteborg/route",
        params={
            "start": "314575,6405775",
            "destination": "319575,6395775",
            "max_speed_mps": 4,
            "format": "png",
        },
    )
    assert got.content == posted.content
    # the crop holds the route with a margin, inside the raster
    minx, miny, maxx, maxy = (float(v) for v in posted.headers["x-bbox"].split(","))
    assert minx < START[0] - 1000 and maxx > DESTINATION[0] + 1000
    assert miny < DESTINATION[1] - 1000 and maxy > START[1] + 1000
    # the drawn path follows the JSON route
    path = gbg.post("/rasters/goteborg/route", json={**body, "format": "json"}).json()["path"]
    middle = path[len(path) // 3 : 2 * len(path) // 3 : 10]
    colours = route_pixel_colours(image, posted.headers["x-bbox"], middle)
    assert sum(c == draw.ROUTE_RGB for c in colours) >= 0.8 * len(colours)
    ends = route_pixel_colours(image, posted.headers["x-bbox"], [path[0], path[-1]])
    assert ends == [draw.START_RGB, draw.DESTINATION_RGB]


def test_waypoints_png_marks_the_way_points(gbg):
    body = {"start": START, "destination": DESTINATION, "epsilon_m": 50}
    r = gbg.post("/rasters/goteborg/waypoints", json={**body, "format": "png"})
    image = picture(r)
    waypoints = gbg.post("/rasters/goteborg/waypoints", json=body).json()["waypoints"]
    colours = route_pixel_colours(image, r.headers["x-bbox"], waypoints[1:-1])
    assert colours and all(c == draw.WAYPOINT_RGB for c in colours)
    got = gbg.get(
        "/rasters/goteborg/waypoints",
        params={
            "start": "314575,6405775",
            "destination": "319575,6395775",
            "epsilon_m": 50,
            "format": "png",
        },
    )
    assert got.content == r.content


@pytest.mark.parametrize(
    ("path", "params", "status", "code"),
    [
        ("route", {"destination": ",".join(map(str, SEA))}, 422, "endpoint_no_go"),
        ("waypoints", {"destination": "0,0"}, 422, "point_outside_raster"),
        ("route", {"format": "gif"}, 422, "validation_error"),
        ("waypoints", {"epsilon_m": -1}, 422, "validation_error"),
    ],
)
def test_route_png_errors_stay_json(gbg, path, params, status, code):
    query = {"start": "314575,6405775", "destination": "319575,6395775", "format": "png", **params}
    error(gbg.get(f"/rasters/goteborg/{path}", params=query), status, code)


def test_route_png_no_route(api):
    body = {"start": [600005, 6699995], "destination": [600055, 6699945], "format": "png"}
    assert "no route in raster 'diagonal'" in error(
        api.post("/rasters/diagonal/route", json=body), 422, "no_route"
    )


def test_route_png_on_a_tiny_raster(api):
    body = {"start": [600005, 6699955], "destination": [600115, 6699955], "format": "png"}
    image = picture(api.post("/rasters/corridor/route", json=body))
    assert image.size == (1024, 853)  # the whole 120 m x 100 m raster, scaled up


def test_openapi_documents_the_pictures(gbg):
    spec = gbg.get("/openapi.json").json()
    preview = spec["paths"]["/rasters/{name}/preview.png"]["get"]
    assert "image/png" in preview["responses"]["200"]["content"]
    assert "304" in preview["responses"]
    route = spec["paths"]["/rasters/{name}/route"]["post"]["responses"]["200"]["content"]
    assert {"application/json", "image/png"} <= set(route)
