# -*- coding: utf-8 -*-
"""Checks of client/costrasterkit.py that run unchanged under Python 2.7 and 3.x.

tests/test_client.py runs each ``check_*`` under the suite's Python 3 (one test each),
and runs this file as a script under a real Python 2.7 (and 3.8 if found)::

    python2.7 tests/client_checks.py '{"server": URL, "silent": URL, ...}'

which runs every check, prints ``ok NAME`` or ``FAIL NAME`` and a traceback for each, and
exits 1 if any failed. ``urls``: ``server`` serves the test rasters of conftest's
``served_folder``; ``silent`` accepts connections and never answers; ``refused`` has
nothing listening; ``canned`` answers with broken or odd HTTP (see test_client.py).
"""

import ast
import json
import os
import sys
import time
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
CLIENT_FILE = os.path.join(os.path.dirname(HERE), "client", "costrasterkit.py")
sys.path.insert(0, os.path.dirname(CLIENT_FILE))

import costrasterkit as ck  # noqa: E402

#: The test rasters' upper-left corner (conftest.ORIGIN) and cell size (10 m).
X0, Y0, RES = 600000.0, 6700000.0, 10.0
NAMES = ["corridor", "diagonal", "oblong", "tagged", "walled"]

#: Modules of the Python 2.7 standard library the client may import.
STDLIB_27 = frozenset("""
    __future__ base64 binascii calendar codecs collections contextlib copy datetime email.utils
    errno functools hashlib httplib io itertools json logging math numbers os platform random re
    socket string struct sys threading time traceback types urllib urllib2 urlparse uuid
    warnings zlib
""".split())
#: Python 3 names the client may import in a ``try`` whose ``except ImportError`` falls
#: back to the Python 2.7 module.
PY3_COUNTERPARTS = frozenset(["http.client", "urllib.error", "urllib.parse",
                              "urllib.request"])


def centre(col, row):
    """Map coordinates of a test raster's cell centre."""
    return (X0 + (col + 0.5) * RES, Y0 - (row + 0.5) * RES)


def raises(kind, call, *args, **kwargs):
    """The exception ``call`` raises, which must be of class ``kind``."""
    try:
        call(*args, **kwargs)
    except kind as exc:
        return exc
    except Exception as exc:
        got = "%s: %s" % (type(exc).__name__, exc)
    else:
        got = "nothing was raised"
    raise AssertionError("expected %s, %s" % (kind.__name__, got))


def close(got, want, tol=1e-9):
    assert abs(got - want) <= tol * max(1.0, abs(want)), "got %r, want %r" % (got, want)


# -- the plain API ------------------------------------------------------------------


def check_healthz(urls):
    answer = ck.Client(urls["server"]).healthz()
    assert answer["status"] == "ok", answer
    assert sorted(answer["rasters"]) == NAMES, answer


def check_rasters_and_raster(urls):
    client = ck.Client(urls["server"])
    assert sorted(r["name"] for r in client.rasters()) == NAMES
    corridor = client.raster("corridor")
    assert corridor["bounds"] == [X0, Y0 - 100, X0 + 120, Y0], corridor
    assert corridor["shape"] == [10, 12] and corridor["max_cost"] == 90, corridor
    assert client.raster("tagged")["max_cost"] == 200


def check_resistance(urls):
    client = ck.Client(urls["server"])
    # Along the road (row 5, cost 0): one second at 4 m/s covers 4 m, no resistance.
    road = client.resistance("corridor", centre(0, 5), centre(7, 5), 1, 4)
    assert road["resistance"] == 0.0 and road["path"] == "least_cost", road
    close(road["distance_m"], 4.0)
    assert road["reached_destination"] is False
    # Straight at the wall (col 8): 10 m in cells of r = 2/3 (7.5 s), 5 m more to the
    # wall's edge (3.75 s), then standing: 15 m in 60 s, 1 - 0.25 / 4 = 0.9375.
    wall = client.resistance("corridor", centre(6, 2), centre(10, 2), 60, 4, path="straight")
    close(wall["resistance"], 0.9375)
    close(wall["distance_m"], 15.0)
    assert wall["blocked"] is True and wall["blocked_reason"] == "no_go_cell", wall
    assert (wall["blocked_at"]["col"], wall["blocked_at"]["row"]) == (8, 2), wall
    # The least-cost path goes round through the gap at row 5 and is not stopped.
    detour = client.resistance("corridor", centre(6, 2), centre(10, 2), 60, 4)
    assert detour["blocked"] is False and detour["resistance"] < 0.9375, detour
    pixel = client.resistance("corridor", (6, 2), (10, 2), 60, 4, path="straight",
                              crs="pixel")
    close(pixel["resistance"], 0.9375)


def check_route(urls):
    client = ck.Client(urls["server"])
    route = client.route("corridor", centre(0, 5), centre(7, 5), max_speed_mps=4)
    close(route["cost_m"], 70.0)
    close(route["length_m"], 70.0)
    close(route["travel_time_s"], 17.5)
    assert route["cell_count"] == 8 and len(route["path"]) == 8, route
    assert route["path"][0] == list(centre(0, 5)) and route["path"][-1] == list(centre(7, 5))
    assert client.route("corridor", centre(0, 5), centre(7, 5))["travel_time_s"] is None
    feature = client.route("corridor", (0, 5), (7, 5), crs="pixel", format="geojson")
    assert feature["type"] == "Feature", feature
    assert len(feature["geometry"]["coordinates"]) == 8, feature


def check_waypoints(urls):
    client = ck.Client(urls["server"])
    straight = client.waypoints("corridor", centre(0, 5), centre(7, 5))
    assert straight["waypoints"] == [list(centre(0, 5)), list(centre(7, 5))], straight
    assert straight["epsilon_m"] == 12.5, straight  # the service's default, not the client's
    assert client.waypoints("corridor", centre(0, 5), centre(7, 5),
                            epsilon_m=50)["epsilon_m"] == 50


def check_line(urls):
    client = ck.Client(urls["server"])
    road = client.line("corridor", (0, 5), (3, 5), crs="pixel")
    assert road["cells"] == [[0, 5], [1, 5], [2, 5], [3, 5]], road
    assert road["resistance"] == [0.0] * 4 and road["passable"] is True, road
    assert road["first_no_go"] is None
    wall = client.line("corridor", centre(6, 2), centre(10, 2))
    assert wall["passable"] is False, wall
    assert (wall["first_no_go"]["col"], wall["first_no_go"]["row"]) == (8, 2), wall


def tiff_size(data):
    """``(width, height)`` from a little-endian GeoTIFF's first directory (stdlib only)."""
    import struct

    assert data[:4] == b"II*\x00", data[:8]
    (first,) = struct.unpack("<I", data[4:8])
    (count,) = struct.unpack("<H", data[first:first + 2])
    size = {}
    for i in range(count):
        tag, kind, _, value = struct.unpack("<HHII", data[first + 2 + 12 * i:
                                                          first + 14 + 12 * i])
        if tag in (256, 257):  # ImageWidth, ImageLength (SHORT or LONG)
            size[tag] = value & 0xFFFF if kind == 3 else value
    return size[256], size[257]


def check_cost_distance(urls):
    client = ck.Client(urls["server"])
    data = client.cost_distance("corridor", [centre(0, 5)])
    assert isinstance(data, bytes) and tiff_size(data) == (12, 10), len(data)
    back = client.cost_distance("corridor", [centre(0, 5), centre(11, 0)], output="direction",
                                corner_cutting=True)
    assert tiff_size(back) == (12, 10)
    cropped = client.cost_distance("corridor", [(0, 5)], max_cost_m=45, crs="pixel")
    assert tiff_size(cropped) == (7, 10), tiff_size(cropped)
    exc = raises(ck.EndpointNoGo, client.cost_distance, "corridor", [centre(8, 0)])
    assert exc.code == "endpoint_no_go" and exc.status == 422, exc
    raises(ck.InvalidRequest, client.cost_distance, "corridor", [])


def check_isochrone(urls):
    client = ck.Client(urls["server"])
    answer = client.isochrone("corridor", centre(0, 5), 2.0, [40, 10])
    assert answer["type"] == "FeatureCollection", answer
    times = [f["properties"]["time_s"] for f in answer["features"]]
    assert times == [10.0, 40.0], times
    cells = [f["properties"]["cells"] for f in answer["features"]]
    assert cells[0] < cells[1], cells
    assert answer["features"][0]["geometry"]["type"] == "Polygon", answer
    data = client.isochrone("corridor", (0, 5), 2.0, [30], crs="pixel", format="geotiff")
    assert isinstance(data, bytes) and data[:4] == b"II*\x00"
    raises(ck.InvalidRequest, client.isochrone, "corridor", centre(0, 5), 2.0, [])


def check_neighbours_16(urls):
    client = ck.Client(urls["server"])
    eight = client.route("corridor", centre(0, 0), centre(11, 9))
    sixteen = client.route("corridor", centre(0, 0), centre(11, 9), neighbours=16)
    assert (eight["neighbours"], sixteen["neighbours"]) == (8, 16), (eight, sixteen)
    assert sixteen["cost_m"] < eight["cost_m"], (sixteen["cost_m"], eight["cost_m"])
    points = client.waypoints("corridor", centre(0, 0), centre(11, 9), neighbours=16)
    close(points["cost_m"], sixteen["cost_m"])
    step = client.resistance("corridor", centre(0, 0), centre(11, 9), 30, 1, neighbours=16)
    assert step["neighbours"] == 16 and 0 <= step["resistance"] <= 1, step
    raises(ck.InvalidRequest, client.route, "corridor", centre(0, 0), centre(1, 1),
           neighbours=12)


def check_url_from_argument_env_default(urls):
    saved = os.environ.pop(ck.URL_ENV, None)
    try:
        assert ck.Client().url == ck.DEFAULT_URL == "http://127.0.0.1:8000"
        os.environ[ck.URL_ENV] = urls["server"] + "/"
        assert ck.Client().url == urls["server"]
        assert ck.Client().healthz()["status"] == "ok"
        assert ck.Client("http://127.0.0.1:1").url == "http://127.0.0.1:1"
    finally:
        os.environ.pop(ck.URL_ENV, None)
        if saved is not None:
            os.environ[ck.URL_ENV] = saved


def check_proxy_not_used_for_loopback(urls):
    saved = dict((k, os.environ.get(k)) for k in ("http_proxy", "HTTP_PROXY"))
    os.environ["http_proxy"] = os.environ["HTTP_PROXY"] = urls["refused"]
    try:
        assert ck.Client(urls["server"]).healthz()["status"] == "ok"
    finally:
        for key, value in saved.items():
            os.environ.pop(key, None)
            if value is not None:
                os.environ[key] = value


def check_bad_arguments(urls):
    assert "http://HOST:PORT" in str(raises(ValueError, ck.Client, "127.0.0.1:8000"))
    for timeout in (0, -1, "5", float("nan"), True):
        raises(ValueError, ck.Client, urls["server"], timeout)
    assert ck.Client(urls["server"], 2).timeout == 2.0
    assert ck.Client(urls["server"]).timeout == ck.DEFAULT_TIMEOUT_S
    client = ck.Client(urls["server"])
    assert "start" in str(raises(TypeError, client.line, "corridor", "abc", (0, 0)))
    raises(TypeError, client.line, "corridor", (0, 0), None)
    raises(ValueError, ck.costRaster, "corridor", 90, 12.5, urls["server"],
           coordinates="lonlat")
    raises(TypeError, ck.costRaster, "corridor", None, 12.5, urls["server"])


# -- the thesis' interface ------------------------------------------------------------


def check_costraster_resistance(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, url=urls["server"])
    assert terrain.name == "corridor" and terrain.maxCost == 90 and terrain.epsilon == 12.5
    straight = terrain.timesliceResistance(centre(6, 2), centre(10, 2), 60, 4, shpath=False)
    assert type(straight) is float
    close(straight, 0.9375)
    shortest = terrain.timesliceResistance(centre(6, 2), centre(10, 2), 60, 4)
    answer = terrain.client.resistance("corridor", centre(6, 2), centre(10, 2), 60, 4)
    assert shortest == answer["resistance"] and 0 <= shortest < 0.9375, (shortest, answer)
    assert terrain.timesliceResistance(centre(0, 5), centre(7, 5), 1, 4) == 0.0
    in_pixels = ck.costRaster("corridor", 90, 12.5, url=urls["server"], coordinates="pixel")
    close(in_pixels.timesliceResistance((6, 2), (10, 2), 60, 4, shpath=False), 0.9375)
    close(terrain.timesliceResistance((6, 2), (10, 2), 60, 4, shpath=False,
                                      coordinates="pixel"), 0.9375)


def check_costraster_waypoints(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, url=urls["server"])
    points = terrain.shortest_path_waypoints(centre(6, 2), centre(10, 2))
    assert len(points) >= 3, points  # the wall at col 8 forces a detour through row 5
    assert points[0] == centre(6, 2) and points[-1] == centre(10, 2), points
    for x, y in points:
        assert type(x) is float and type(y) is float, points
    for a, b in zip(points, points[1:]):
        assert terrain.client.line("corridor", a, b)["passable"], (a, b)
    cells = terrain.shortest_path_waypoints((6, 2), (10, 2), coordinates="pixel")
    assert cells == [(int((x - X0) / RES), int((Y0 - y) / RES)) for x, y in points], cells
    assert all(type(c) is int for cell in cells for c in cell), cells


# -- issue 7: alternatives, several legs, path check -----------------------------------


def check_route_alternatives(urls):
    client = ck.Client(urls["server"])
    main = client.route("corridor", (6, 2), (10, 2), crs="pixel")
    many = client.route("corridor", (6, 2), (10, 2), crs="pixel", alternatives=3,
                        max_stretch=3)
    routes = many["alternatives"]
    assert 1 <= len(routes) <= 3 and routes[0]["path"] == main["path"], many
    costs = [r["cost_m"] for r in routes]
    assert costs == sorted(costs) and costs[-1] <= 3 * main["cost_m"] * (1 + 1e-9), costs
    assert (many["alternatives_note"] is None) == (len(routes) == 3), many
    error = raises(ck.InvalidRequest, client.route, "corridor", (0, 5), (7, 5), crs="pixel",
                   alternatives=9)
    assert "alternatives" in error.detail, error.detail


def check_costraster_alternative_routes(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, url=urls["server"])
    routes = terrain.alternative_routes(centre(6, 2), centre(10, 2), 2)
    assert 1 <= len(routes) <= 2, routes
    assert routes[0] == terrain.shortest_path_waypoints(centre(6, 2), centre(10, 2)), routes
    for points in routes:
        assert points[0] == centre(6, 2) and points[-1] == centre(10, 2), points
        assert all(type(x) is float and type(y) is float for x, y in points), points
    assert terrain.alternative_routes(centre(0, 5), centre(7, 5), 1) == [
        [centre(0, 5), centre(7, 5)]]


def check_resistance_then(urls):
    client = ck.Client(urls["server"])
    out = client.resistance("corridor", (0, 5), (3, 5), 1000, 1, crs="pixel",
                            then=[(6, 5), (2, 5)])
    assert (out["waypoints_passed"], out["waypoints_total"]) == (3, 3), out
    assert out["reached_destination"] is True, out
    close(out["distance_m"], 100.0)  # 30 + 30 + 40 m along the cheap row
    close(out["resistance"], 0.0)
    short = client.resistance("corridor", (0, 5), (3, 5), 45, 1, crs="pixel", then=[(6, 5)])
    assert short["waypoints_passed"] == 1 and short["reached_destination"] is False, short
    close(short["distance_m"], 45.0)


def check_path_check(urls):
    client = ck.Client(urls["server"])
    out = client.path_check("corridor", [(6, 2), (10, 2), (10, 5)], 2, crs="pixel")
    assert out["all_passable"] is False and out["blocked_legs"] == [0], out
    wall, down = out["legs"]
    assert (wall["first_no_go"]["cell"]["col"], wall["first_no_go"]["cell"]["row"]) == (8, 2)
    assert wall["detour"]["waypoints"][0] == list(centre(6, 2)), wall
    close(down["straight_time_s"], 80.0 / 2)  # 10 m * (3+3)/2 twice, 10 m * (3+1)/2; 2 m/s
    close(out["total_time_s"], down["straight_time_s"] + wall["detour"]["travel_time_s"])
    terrain = ck.costRaster("walled", 90, 12.5, url=urls["server"])
    checked = terrain.check_path([(0, 0), (7, 0)], 1.0, coordinates="pixel")
    assert checked["legs"][0]["detour_error"]["code"] == "no_route", checked
    assert checked["total_time_s"] is None, checked


def check_costraster_filename_is_a_path(urls):
    assert ck.costRaster("/home/olof/geodata/corridor.tif", 90, 12.5, urls["server"]).name \
        == "corridor"
    error = raises(ck.RasterNotFound, ck.costRaster, "C:\\geodata\\cost_raster.tif", 90,
                   12.5, urls["server"])
    assert "'cost_raster'" in error.detail, error.detail


def check_costraster_max_cost(urls):
    assert ck.costRaster("tagged", 200, 12.5, url=urls["server"]).maxCost == 200
    error = raises(ck.MaxCostMismatch, ck.costRaster, "tagged", 90, 12.5, url=urls["server"])
    assert isinstance(error, ValueError) and isinstance(error, ck.CostRasterError)
    assert "90" in str(error) and "200" in str(error), str(error)


# -- errors from the service ----------------------------------------------------------


def check_raster_not_found(urls):
    error = raises(ck.RasterNotFound, ck.Client(urls["server"]).raster, "nope")
    assert (error.status, error.code) == (404, "raster_not_found"), error
    assert "'nope'" in error.detail and "corridor" in error.detail, error.detail
    assert isinstance(error, LookupError) and isinstance(error, ck.APIError)
    assert error.detail in str(error) and error.url == urls["server"] + "/rasters/nope"
    raises(ck.RasterNotFound, ck.costRaster, "nope", 90, 12.5, url=urls["server"])


def check_point_outside_raster(urls):
    client = ck.Client(urls["server"])
    error = raises(ck.PointOutsideRaster, client.resistance, "corridor", (0, 0), centre(1, 1),
                   60, 4)
    assert (error.status, error.code) == (422, "point_outside_raster"), error
    assert "start" in error.detail and isinstance(error, ValueError), error.detail
    raises(ck.PointOutsideRaster, client.line, "corridor", (0, 0), (99, 0), crs="pixel")


def check_endpoint_no_go(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, url=urls["server"])
    error = raises(ck.EndpointNoGo, terrain.shortest_path_waypoints, centre(0, 5),
                   centre(8, 2))
    assert (error.status, error.code) == (422, "endpoint_no_go"), error
    assert "destination" in error.detail, error.detail


def check_no_route(urls):
    client = ck.Client(urls["server"])
    error = raises(ck.NoRoute, client.route, "walled", (1, 1), (6, 1), crs="pixel")
    assert (error.status, error.code) == (422, "no_route"), error
    raises(ck.NoRoute, ck.costRaster("walled", 90, 12.5, urls["server"], coordinates="pixel")
           .timesliceResistance, (1, 1), (6, 1), 60, 4)


def check_invalid_request(urls):
    client = ck.Client(urls["server"])
    error = raises(ck.InvalidRequest, client.resistance, "corridor", centre(0, 5),
                   centre(7, 5), 2e6, 4)  # beyond the service's longest time step
    assert (error.status, error.code) == (422, "validation_error"), error
    assert "time_step_s" in error.detail, error.detail
    # A message with non-ASCII text prints under Python 2 as well.
    odd = raises(ck.InvalidRequest, client.resistance, "corridor", centre(0, 5),
                 centre(7, 5), 60, 4, path=u"\u00f6kv\u00e4g")
    assert u"\u00f6kv\u00e4g" in odd.detail and "path" in str(odd), odd.detail
    raises(ck.InvalidRequest, client.line, "corridor", (0, 0), (1, 1), crs="mars")


def check_other_code_is_a_plain_api_error(urls):
    error = raises(ck.APIError, ck.Client(urls["canned"] + "/internal").healthz)
    assert type(error) is ck.APIError, type(error)
    assert (error.status, error.code) == (500, "internal_error"), error
    assert error.detail == "internal error; the server log has details", error.detail


# -- transport failures and broken answers ---------------------------------------------


def check_refused(urls):
    error = raises(ck.ServiceUnavailable, ck.Client(urls["refused"]).healthz)
    assert type(error) is ck.ServiceUnavailable, type(error)
    text = str(error)
    assert "refused" in text and urls["refused"] in text, text
    assert "make serve" in text and "costrasterkit serve" in text, text
    raises(ck.ServiceUnavailable, ck.costRaster, "corridor", 90, 12.5, urls["refused"])


def check_timeout(urls):
    began = time.time()
    error = raises(ck.ServiceTimeout, ck.Client(urls["silent"], timeout=0.5).healthz)
    elapsed = time.time() - began
    assert 0.4 <= elapsed < 5, elapsed
    assert isinstance(error, ck.ServiceUnavailable), type(error)
    assert "0.5 s" in str(error) and urls["silent"] in str(error), str(error)
    raises(ck.ServiceTimeout, ck.costRaster, "corridor", 90, 12.5, urls["silent"], 0.3)


def check_not_json(urls):
    error = raises(ck.BadResponse, ck.Client(urls["canned"] + "/notjson").healthz)
    assert error.status == 200 and "not JSON" in str(error) and "<html>" in str(error), error


def check_truncated(urls):
    error = raises(ck.ConnectionDropped, ck.Client(urls["canned"] + "/truncated").healthz)
    assert isinstance(error, ck.ServiceUnavailable) and error.retry_after is None, error
    assert "closed the connection" in str(error) or "cut short" in str(error), str(error)


def check_error_status_without_error_body(urls):
    error = raises(ck.ServiceBusy, ck.Client(urls["canned"] + "/htmlerror").healthz)
    assert isinstance(error, ck.ServiceUnavailable) and isinstance(error, ck.APIError)
    assert (error.status, error.code, error.retry_after) == (502, None, None), error
    assert "Bad Gateway" in str(error) and "Bad Gateway" in error.detail, str(error)


def check_hang_up(urls):
    error = raises(ck.ConnectionDropped, ck.Client(urls["canned"] + "/hangup").healthz)
    assert "closed the connection" in str(error), str(error)


def check_answer_missing_a_field(urls):
    error = raises(ck.BadResponse, ck.costRaster, "corridor", 90, 12.5,
                   urls["canned"] + "/wrongshape")
    assert "'max_cost'" in str(error), str(error)


def check_resistance_out_of_range(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, urls["canned"] + "/badvalue")
    error = raises(ck.BadResponse, terrain.timesliceResistance, (0, 0), (1, 1), 60, 4)
    assert "1.5" in str(error), str(error)


# -- sight and slope (corridor has elevation: a 6 m ridge along row 3) ---------------

#: A 2 m eye at col 4, row 0 of the corridor: the ridge hides rows 4..9 from it.
OBSERVER = {"point": (4, 0), "eye_height_m": 2, "target_height_m": 2, "range_m": 1000}


def check_viewshed(urls):
    client = ck.Client(urls["server"])
    seen = client.viewshed("corridor", [OBSERVER], crs="pixel")
    assert seen["visible_cells"] == 4 * 12 + 3, seen
    bare = client.viewshed("corridor", [centre(4, 0)])  # a plain point: default heights
    assert bare["observers"][0]["range_m"] == 3000, bare
    error = raises(ck.NoElevation, client.viewshed, "walled", [(0, 0)], crs="pixel")
    assert error.code == "no_elevation" and error.status == 422, error
    raises(ValueError, client.viewshed, "corridor", [])
    raises(ValueError, client.viewshed, "corridor", [{"range_m": 5}])


def check_concealed_route(urls):
    client = ck.Client(urls["server"])
    route = client.concealed_route("corridor", (0, 1), (7, 1), [OBSERVER], crs="pixel",
                                   max_speed_mps=4)
    close(route["weighted_cost_m"], route["cost_m"] + 5 * route["exposed_cost_m"])
    assert 0 < route["exposed_share"] < 1 and route["cost_m"] > 210, route
    open_ = client.concealed_route("corridor", (0, 1), (7, 1), [OBSERVER], crs="pixel",
                                   exposure_weight=0)
    close(open_["cost_m"], 210.0)
    close(open_["exposed_share"], 1.0)


def check_costraster_concealed_waypoints(urls):
    terrain = ck.costRaster("corridor", 90, 0.0, urls["server"], coordinates="pixel")
    points = terrain.concealed_waypoints((0, 1), (7, 1), [OBSERVER])
    assert points[0] == (0, 1) and points[-1] == (7, 1), points
    assert max(row for _, row in points) >= 4, points  # it went behind the ridge
    plain = terrain.concealed_waypoints((0, 1), (7, 1), [OBSERVER], exposureWeight=0)
    assert plain == [(0, 1), (7, 1)], plain


def check_slope_distance(urls):
    client = ck.Client(urls["server"])
    flat = client.route("corridor", (0, 0), (7, 9), crs="pixel")
    steep = client.route("corridor", (0, 0), (7, 9), crs="pixel", slope_distance=True)
    assert steep["slope_distance"] is True and steep["cost_m"] > flat["cost_m"], steep
    step = client.resistance("corridor", (0, 0), (7, 9), 1e5, 4, crs="pixel",
                             slope_distance=True)
    close(step["time_s"], steep["cost_m"] / 4)
    raises(ck.NoElevation, client.route, "walled", (0, 0), (2, 2), crs="pixel",
           slope_distance=True)


# -- the file itself ------------------------------------------------------------------


def imported_modules(source):
    """``(module, guarded)`` for every import in ``source``; ``guarded`` if it sits in the
    body of a ``try`` whose ``except ImportError`` imports a fallback instead."""
    tree = ast.parse(source)
    tries = tuple(getattr(ast, name) for name in ("Try", "TryExcept") if hasattr(ast, name))
    guarded = set()
    for node in ast.walk(tree):
        if isinstance(node, tries) and any(
                isinstance(h.type, ast.Name) and h.type.id == "ImportError"
                for h in node.handlers):
            guarded.update(id(statement) for statement in node.body)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend((alias.name, id(node) in guarded) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "relative import in a one-file module"
            found.append((node.module, id(node) in guarded))
    return found


def assert_stdlib_27_only(source):
    """Every import of ``source`` is 2.7 stdlib, or a guarded Python 3 counterpart."""
    found = imported_modules(source)
    for module, guarded in found:
        allowed = STDLIB_27 | (PY3_COUNTERPARTS if guarded else frozenset())
        assert module in allowed, "the client imports %s, not in the Python 2.7 standard " \
            "library" % module
    return found


def check_imports_only_the_27_stdlib(urls):
    with open(CLIENT_FILE, "rb") as handle:
        found = assert_stdlib_27_only(handle.read())
    assert ("urllib2", False) in found and ("urllib.request", True) in found, found


CHECKS = sorted((name, check) for name, check in globals().items()
                if name.startswith("check_"))


def main(argv):
    """Run every check against the URLs given as JSON; exit status 1 if one failed."""
    urls = json.loads(argv[1])
    failed = 0
    for name, check in CHECKS:
        try:
            check(urls)
        except Exception:
            failed += 1
            sys.stdout.write("FAIL %s\n%s\n" % (name, traceback.format_exc()))
        else:
            sys.stdout.write("ok %s\n" % name)
    sys.stdout.write("%d of %d checks failed under Python %s\n"
                     % (failed, len(CHECKS), sys.version.split()[0]))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
