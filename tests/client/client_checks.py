# -*- coding: utf-8 -*-
"""Checks of client/costrasterkit.py that run unchanged under Python 2.7 and 3.x.

tests/test_client.py runs each ``check_*`` under the suite's Python 3 (one test each),
and runs this file as a script under a real Python 2.7 (and 3.8 if found)::

    python2.7 tests/client_checks.py '{"server": URL, "silent": URL, ...}'

which runs every check, prints ``ok NAME`` or ``FAIL NAME`` and a traceback for each, and
exits 1 if any failed. ``urls``: ``server`` serves the test rasters of conftest's
``served_folder``; ``silent`` accepts connections and never answers; ``refused`` has
nothing listening; ``canned`` answers with broken or odd HTTP; ``flaky`` fails on
purpose (503, 504, 502, hang-ups), then forwards to ``server``, counting requests (see
test_client.py).
"""

import ast
import json
import logging
import os
import sys
import time
import traceback
import uuid

try:  # Python 3
    from urllib.request import ProxyHandler, build_opener
except ImportError:  # Python 2.7
    from urllib2 import ProxyHandler, build_opener

HERE = os.path.dirname(os.path.abspath(__file__))
CLIENT_FILE = os.path.join(os.path.dirname(os.path.dirname(HERE)), "client", "costrasterkit.py")
sys.path.insert(0, os.path.dirname(CLIENT_FILE))

import costrasterkit as ck  # noqa: E402

#: The test rasters' upper-left corner (conftest.ORIGIN) and cell size (10 m).
X0, Y0, RES = 600000.0, 6700000.0, 10.0
NAMES = ["corridor", "diagonal", "oblong", "tagged", "walled"]

#: The bearer token of the ``secured`` server (test_client.py starts it with this one).
TOKEN = "client-checks-token"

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


# Straight at the corridor's wall: 15 m less the 1 mm a stopped unit stands short of it,
# in 60 s at 4 m/s.
WALL = 1 - (15 - 0.001) / 240.0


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
    # wall's edge (3.75 s) less the 1 mm it stands short of it, then standing: 14.999 m in
    # 60 s, 1 - 14.999 / 240 = 0.93750417.
    wall = client.resistance("corridor", centre(6, 2), centre(10, 2), 60, 4, path="straight")
    close(wall["resistance"], WALL)
    close(wall["distance_m"], 14.999)
    assert wall["blocked"] is True and wall["blocked_reason"] == "no_go_cell", wall
    assert (wall["blocked_at"]["col"], wall["blocked_at"]["row"]) == (8, 2), wall
    # The least-cost path goes round through the gap at row 5 and is not stopped.
    detour = client.resistance("corridor", centre(6, 2), centre(10, 2), 60, 4)
    assert detour["blocked"] is False and detour["resistance"] < 0.9375, detour
    pixel = client.resistance("corridor", (6, 2), (10, 2), 60, 4, path="straight",
                              crs="pixel")
    close(pixel["resistance"], WALL)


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
    close(straight, WALL)
    shortest = terrain.timesliceResistance(centre(6, 2), centre(10, 2), 60, 4)
    answer = terrain.client.resistance("corridor", centre(6, 2), centre(10, 2), 60, 4)
    assert shortest == answer["resistance"] and 0 <= shortest < 0.9375, (shortest, answer)
    assert terrain.timesliceResistance(centre(0, 5), centre(7, 5), 1, 4) == 0.0
    in_pixels = ck.costRaster("corridor", 90, 12.5, url=urls["server"], coordinates="pixel")
    close(in_pixels.timesliceResistance((6, 2), (10, 2), 60, 4, shpath=False), WALL)
    close(terrain.timesliceResistance((6, 2), (10, 2), 60, 4, shpath=False,
                                      coordinates="pixel"), WALL)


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


def check_scenarios(urls):
    client = ck.Client(urls["server"])
    sid = "client-%s" % uuid.uuid4().hex[:8]
    x, y = centre(3, 5)
    ring = [[x - 3, y - 3], [x + 3, y - 3], [x + 3, y + 3], [x - 3, y + 3], [x - 3, y - 3]]
    block = {"id": "block", "geometry": {"type": "Polygon", "coordinates": [ring]},
             "effect": "no_go"}
    stored = client.put_scenario("corridor", sid, [block])
    assert stored["scenario"] == sid and stored["cells_changed"] == 1, stored
    assert stored["obstacles"][0]["changed"]["cell_list"] == [[3, 5]], stored
    base = client.route("corridor", centre(0, 5), centre(7, 5))
    changed = client.route("corridor", centre(0, 5), centre(7, 5), scenario=sid)
    assert changed["scenario"] == sid and base["scenario"] is None, changed
    assert changed["cost_m"] > base["cost_m"] == 70.0, (changed, base)
    step = client.resistance("corridor", centre(0, 5), centre(7, 5), 20, 4, scenario=sid)
    assert step["resistance"] > 0 and step["scenario"] == sid, step
    assert sid in [s["scenario"] for s in client.scenarios("corridor")]
    assert client.scenario("corridor", sid)["obstacle_count"] == 1
    terrain = ck.costRaster("corridor", 90, 12.5, url=urls["server"], scenario=sid)
    assert terrain.timesliceResistance(centre(0, 5), centre(7, 5), 20, 4) == step["resistance"]
    batch = terrain.timeslicesResistance([(centre(0, 5), centre(7, 5), 20, 4)])
    assert batch == [step["resistance"]], batch
    terrain.scenario = None
    assert terrain.timesliceResistance(centre(0, 5), centre(7, 5), 20, 4) == 0.0
    # One obstacle more, then removed again.
    ford = dict(block, id="ford", effect="go")
    assert client.put_obstacle("corridor", sid, ford)["obstacle_count"] == 2
    assert client.delete_obstacle("corridor", sid, "ford")["obstacle_count"] == 1
    assert client.delete_scenario("corridor", sid)["deleted"] is True
    error = raises(ck.APIError, client.route, "corridor", centre(0, 5), centre(7, 5),
                   scenario=sid)
    assert error.code == "scenario_not_found" and error.status == 404, error
    raises(ck.APIError, ck.costRaster, "corridor", 90, 12.5, url=urls["server"],
           scenario=sid)
    raises(TypeError, client.route, "corridor", centre(0, 5), centre(7, 5), scenario=5)


def check_path_check(urls):
    client = ck.Client(urls["server"])
    out = client.path_check("corridor", [(6, 2), (10, 2), (10, 5)], 2, crs="pixel")
    assert out["all_passable"] is False and out["blocked_legs"] == [0], out
    wall, down = out["legs"]
    assert (wall["first_no_go"]["cell"]["col"], wall["first_no_go"]["cell"]["row"]) == (8, 2)
    assert wall["detour"]["waypoints"][0] == list(centre(6, 2)), wall
    close(down["straight_time_s"], 80.0 / 2)  # 10 m * (3+3)/2 twice, 10 m * (3+1)/2; 2 m/s
    close(out["total_time_s"], down["straight_time_s"] + wall["detour"]["travel_time_s"])
    knight = client.path_check("corridor", [(6, 2), (10, 2)], 2, crs="pixel", neighbours=16,
                               slope_distance=True)
    assert knight["neighbours"] == 16 and knight["slope_distance"] is True, knight
    assert knight["legs"][0]["detour"]["cost_m"] <= wall["detour"]["cost_m"] + 1e-9, knight
    terrain = ck.costRaster("walled", 90, 12.5, url=urls["server"], snap=False)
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
    terrain = ck.costRaster("corridor", 90, 12.5, url=urls["server"], snap=False)
    error = raises(ck.EndpointNoGo, terrain.shortest_path_waypoints, centre(0, 5),
                   centre(8, 2))
    assert (error.status, error.code) == (422, "endpoint_no_go"), error
    assert "destination" in error.detail, error.detail


def check_no_route(urls):
    client = ck.Client(urls["server"])
    error = raises(ck.NoRoute, client.route, "walled", (1, 1), (6, 1), crs="pixel")
    assert (error.status, error.code) == (422, "no_route"), error
    raises(ck.NoRoute, ck.costRaster("walled", 90, 12.5, urls["server"], coordinates="pixel",
                                     snap=False).timesliceResistance, (1, 1), (6, 1), 60, 4)


def check_costraster_snaps_by_default(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, url=urls["server"])
    assert terrain.snap is True and terrain.snap_max_m == ck.THESIS_SNAP_MAX_M
    # A destination in the wall (column 8): the unit heads for the nearest cell it can
    # reach, column 7 of that row (a tie with column 9 goes to the lower column).
    r = terrain.timesliceResistance(centre(0, 5), centre(8, 2), 60, 4)
    assert type(r) is float and 0.0 <= r < 1.0, r
    assert terrain.timesliceResistance(centre(8, 2), centre(0, 5), 60, 4) == 1.0  # in NO-GO
    far = terrain.timesliceResistance(centre(0, 5), centre(8, 2), 1e5, 4)
    assert type(far) is float and 0.0 <= far <= 1.0, far
    points = terrain.shortest_path_waypoints(centre(0, 5), centre(8, 2))
    shore = (centre(7, 2)[0] + 4.999, centre(7, 2)[1])  # inside column 7, 1 mm off the wall
    assert points[0] == centre(0, 5), points
    close(points[-1][0], shore[0])
    close(points[-1][1], shore[1])
    checked = terrain.check_path([centre(0, 2), centre(8, 2)], 4.0)  # detours: the same
    end = checked["legs"][0]["detour"]["waypoints"][-1]
    close(end[0], shore[0])
    close(end[1], shore[1])
    # A destination across the wall of "walled": it joins the start's side.
    walled = ck.costRaster("walled", 90, 12.5, urls["server"], coordinates="pixel")
    r = walled.timesliceResistance((1.5, 1.5), (6.5, 1.5), 60, 4)
    assert type(r) is float and 0.0 <= r <= 1.0, r
    assert walled.shortest_path_waypoints((1.5, 1.5), (6.5, 1.5))[-1] == (3, 1)
    steps = [((1.5, 1.5), (6.5, 1.5), 60, 4), ((4.5, 1.5), (6.5, 1.5), 60, 4)]
    got = walled.timeslicesResistance(steps)
    assert got[0] == r and got[1] == 1.0, got
    alternatives = walled.alternative_routes((1.5, 1.5), (6.5, 1.5), 2)
    assert alternatives[0][-1] == (3, 1), alternatives


def check_client_snap_options(urls):
    client = ck.Client(urls["server"])
    wall, start = centre(8, 2), centre(0, 5)
    raises(ck.EndpointNoGo, client.route, "corridor", start, wall)
    route = client.route("corridor", start, wall, snap=True)
    assert route["snapped_start"] is None, route
    snapped = route["snapped_destination"]
    assert (snapped["col"], snapped["row"]) == (7, 2), snapped
    close(snapped["distance_m"], 5.001)
    error = raises(ck.NoRoute, client.route, "corridor", start, wall, snap=True, snap_max_m=1)
    assert "snap_max_m 1 m" in error.detail, error.detail
    points = client.waypoints("corridor", start, wall, snap=True)["waypoints"]
    assert points[-1] == snapped["point"], points  # they end at the snapped point itself
    step = client.resistance("corridor", start, wall, 60, 4, snap=True, snap_max_m=20)
    assert step["snapped_destination"]["col"] == 7, step
    batch = client.resistance_batch("corridor", [
        {"start": start, "destination": wall, "time_step_s": 60, "max_speed_mps": 4},
        {"start": start, "destination": wall, "time_step_s": 60, "max_speed_mps": 4,
         "snap": False}], snap=True)
    assert batch[0]["snapped_destination"]["col"] == 7, batch
    assert isinstance(batch[1], ck.EndpointNoGo), batch
    check = client.path_check("corridor", [centre(0, 2), wall], 4.0, snap=True)
    assert check["legs"][0]["detour"]["snapped_destination"]["col"] == 7, check
    hidden = client.concealed_route("corridor", start, wall, [centre(11, 9)], snap=True)
    assert hidden["snapped_destination"]["col"] == 7, hidden
    at = urls["refused"]  # arguments are checked before anything is sent
    local(TypeError, ck.Client(at).route, "corridor", start, wall, snap="yes")
    local(ValueError, ck.Client(at).route, "corridor", start, wall, snap_max_m=-1)
    local(ValueError, ck.Client(at).resistance, "corridor", start, wall, 60, 4,
          snap_max_m=float("inf"))
    local(TypeError, ck.costRaster, "corridor", 90, 12.5, at, snap="yes")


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
    knight = client.concealed_route("corridor", (0, 1), (7, 1), [OBSERVER], crs="pixel",
                                    neighbours=16, alternatives=2, max_stretch=2.0)
    assert knight["neighbours"] == 16 and knight["alternatives_requested"] == 2, knight
    assert knight["alternatives"][0]["cost_m"] == knight["cost_m"], knight


def check_costraster_concealed_waypoints(urls):
    terrain = ck.costRaster("corridor", 90, 0.0, urls["server"], coordinates="pixel")
    points = terrain.concealed_waypoints((0, 1), (7, 1), [OBSERVER])
    assert points[0] == (0, 1) and points[-1] == (7, 1), points
    assert max(row for _, row in points) >= 4, points  # it went behind the ridge
    plain = terrain.concealed_waypoints((0, 1), (7, 1), [OBSERVER], exposureWeight=0)
    assert plain == [(0, 1), (7, 1)], plain


def check_objective(urls):
    """``objective=`` reaches route, way points, resistance (and batch, then), path check;
    the concealed route is its time 1 + exposure case; refusals are InvalidObjective."""
    client = ck.Client(urls["server"])
    seen = {"time": 1, "exposure": {"weight": 5, "observers": [OBSERVER]}}
    route = client.route("corridor", (0, 1), (7, 1), crs="pixel", max_speed_mps=4,
                         objective=seen)
    concealed = client.concealed_route("corridor", (0, 1), (7, 1), [OBSERVER], crs="pixel",
                                       max_speed_mps=4)
    block = route["objective"]
    assert route["path"] == concealed["path"], (route, concealed)
    close(block["cost_m"], concealed["weighted_cost_m"])
    close(block["exposed_cost_m"], concealed["exposed_cost_m"])
    close(block["cost_m"], block["time_cost_m"] + 5 * block["exposed_cost_m"])
    assert block["layer"] == {} and block["exposure_weight"] == 5, block
    twice = client.waypoints("corridor", (0, 0), (7, 9), crs="pixel", objective={"time": 2})
    plain = client.waypoints("corridor", (0, 0), (7, 9), crs="pixel")
    close(twice["objective"]["cost_m"], 2 * plain["cost_m"])
    assert plain["objective"] is None, plain
    step = client.resistance("corridor", (0, 1), (7, 1), 1e5, 4, crs="pixel", objective=seen)
    close(step["time_s"], route["travel_time_s"])
    assert step["objective"]["exposure_weight"] == 5, step
    batch = client.resistance_batch("corridor", [
        {"start": (0, 1), "destination": (7, 1), "time_step_s": 1e5, "max_speed_mps": 4},
        {"start": (0, 1), "destination": (7, 1), "time_step_s": 1e5, "max_speed_mps": 4,
         "objective": {"layer": {"forest": 1}}},
    ], crs="pixel", objective=seen)
    close(batch[0]["time_s"], route["travel_time_s"])
    assert isinstance(batch[1], ck.InvalidObjective) and batch[1].code == "no_layers", batch
    check = client.path_check("corridor", [(0, 1), (10, 1)], 4, crs="pixel", objective=seen)
    assert check["objective"]["exposure_weight"] == 5, check
    error = raises(ck.InvalidObjective, client.route, "corridor", (0, 1), (7, 1), crs="pixel",
                   objective={"layer": {"forest": -0.3}})
    assert error.code == "no_layers" and error.status == 422, error
    error = raises(ck.InvalidObjective, client.route, "corridor", (0, 1), (7, 1), crs="pixel",
                   objective={"time": 0})
    assert error.code == "invalid_objective" and "time" in error.detail, error
    raises(TypeError, client.route, "corridor", (0, 1), (7, 1), objective=[1])
    raises(TypeError, client.route, "corridor", (0, 1), (7, 1), objective={"tme": 1})
    raises(ValueError, client.route, "corridor", (0, 1), (7, 1), objective={"time": float("nan")})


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


# -- issue 14: transient failures and retries (urls["flaky"], see test_client.py) -------


def flaky(urls, scenario):
    """``(url, key)``: a fresh key on the flaky server under ``scenario``."""
    key = uuid.uuid4().hex
    return "%s/%s/%s" % (urls["flaky"], scenario, key), key


def served(urls, key):
    """Requests the flaky server has seen for ``key``."""
    opener = build_opener(ProxyHandler({}))
    raw = opener.open(urls["flaky"] + "/count/" + key, timeout=10).read()
    return json.loads(raw.decode("utf-8"))["count"]


def check_busy_503_is_transient(urls):
    url, key = flaky(urls, "503-9-2")
    error = raises(ck.ServiceBusy, ck.Client(url).healthz)
    assert isinstance(error, ck.ServiceUnavailable) and isinstance(error, ck.APIError)
    assert (error.status, error.code, error.retry_after) == (503, "overloaded", 2.0), error
    assert type(error.code) is str and error.attempts == 1, repr(error.code)
    assert "already waiting" in error.detail and "Retry-After 2 s" in str(error), str(error)
    assert served(urls, key) == 1
    raises(ck.ServiceBusy, ck.costRaster, "corridor", 90, 12.5, url)
    plain, _ = flaky(urls, "503-9-x")
    assert raises(ck.ServiceBusy, ck.Client(plain).healthz).retry_after is None


def check_timeout_504_is_transient(urls):
    url, _ = flaky(urls, "504-9")
    error = raises(ck.ServiceBusy, ck.Client(url).resistance, "corridor", centre(0, 5),
                   centre(7, 5), 60, 4)
    assert (error.status, error.code, error.retry_after) == (504, "timeout", None), error
    assert "abandoned" in error.detail and "POST" in str(error), str(error)


def check_bad_gateway_502_without_json(urls):
    url, _ = flaky(urls, "502-9")
    error = raises(ck.ServiceBusy, ck.Client(url).raster, "corridor")
    assert (error.status, error.code) == (502, None), error
    assert "Bad Gateway" in error.detail and "<html>" in str(error), str(error)


def check_server_dies_mid_response(urls):
    for where in ("none", "head", "body", "reset"):
        url, key = flaky(urls, "drop-9-" + where)
        error = raises(ck.ConnectionDropped, ck.Client(url).healthz)
        assert isinstance(error, ck.ServiceUnavailable), (where, error)
        assert "restarted" in str(error) and url in str(error), (where, str(error))
        error = raises(ck.ConnectionDropped, ck.Client(url).resistance, "corridor",
                       centre(0, 5), centre(7, 5), 60, 4)
        assert "POST" in str(error), (where, str(error))
        assert served(urls, key) == 2, where


def check_refused_is_retried_with_exponential_backoff(urls):
    began = time.time()
    error = raises(ck.ServiceUnavailable, ck.Client(urls["refused"], retries=2,
                                                    backoff_s=0.05).healthz)
    elapsed = time.time() - began
    assert error.attempts == 3 and "gave up after 3 attempts" in str(error), str(error)
    assert "refused" in str(error) and 0.15 <= elapsed < 3, elapsed  # 0.05 + 0.1
    url, key = flaky(urls, "504-9")
    began = time.time()
    raises(ck.ServiceBusy, ck.Client(url, retries=3, backoff_s=0.02).healthz)
    assert served(urls, key) == 4 and time.time() - began >= 0.14  # 0.02 + 0.04 + 0.08


def check_retries_then_succeeds(urls):
    url, key = flaky(urls, "503-2-0")
    assert ck.Client(url, retries=2, backoff_s=0.01).healthz()["status"] == "ok"
    assert served(urls, key) == 3
    url, key = flaky(urls, "503-2-0")
    error = raises(ck.ServiceBusy, ck.Client(url, retries=1, backoff_s=0.01).healthz)
    assert error.attempts == 2 and served(urls, key) == 2, error
    for where in ("none", "head", "body", "reset"):  # the thesis' interface, through a hang-up
        url, key = flaky(urls, "drop-1-" + where)
        terrain = ck.costRaster("corridor", 90, 12.5, url, retries=1, backoff_s=0.01)
        close(terrain.timesliceResistance(centre(6, 2), centre(10, 2), 60, 4, shpath=False),
              WALL)
        assert served(urls, key) == 3, where
    url, key = flaky(urls, "504-1")
    rs = ck.Client(url, retries=1, backoff_s=0.01).resistance_batch(
        "corridor", [{"start": centre(0, 5), "destination": centre(7, 5), "time_step_s": 1,
                      "max_speed_mps": 4}])
    assert rs[0]["resistance"] == 0.0 and served(urls, key) == 2, rs


def check_retry_never_after_4xx(urls):
    url, key = flaky(urls, "422-99")
    error = raises(ck.InvalidRequest, ck.Client(url, retries=3, backoff_s=0.01).healthz)
    assert served(urls, key) == 1 and error.status == 422, error
    url, key = flaky(urls, "proxy-0")
    client = ck.Client(url, retries=3, backoff_s=0.01)
    raises(ck.RasterNotFound, client.raster, "nope")
    raises(ck.PointOutsideRaster, client.line, "corridor", (0, 0), (99, 0), crs="pixel")
    assert served(urls, key) == 2


def check_retry_honours_retry_after(urls):
    url, key = flaky(urls, "503-1-1")
    began = time.time()
    assert ck.Client(url, retries=1, backoff_s=0.001).healthz()["status"] == "ok"
    assert 0.95 <= time.time() - began < 5 and served(urls, key) == 2
    # A Retry-After longer than max_wait_s is not waited out: raised at once.
    url, key = flaky(urls, "503-9-30")
    began = time.time()
    error = raises(ck.ServiceBusy, ck.Client(url, retries=3, max_wait_s=0.5).healthz)
    assert time.time() - began < 1 and served(urls, key) == 1, error
    assert error.retry_after == 30 and "not retried" in str(error), str(error)


# -- issue 14: text under Python 2.7 ---------------------------------------------------

GOTEBORG = u"g\u00f6teborg"


class _Lines(object):
    """A stream for logging.StreamHandler: keeps what is written."""

    def __init__(self):
        self.lines = []

    def write(self, text):
        self.lines.append(text)

    def flush(self):
        pass


class _Strict(logging.StreamHandler):
    """Raises what logging would otherwise print to stderr and swallow."""

    def handleError(self, record):
        raise


def as_text(value):
    return value.decode("utf-8") if isinstance(value, bytes) else value


def assert_mixes(error, name):
    """The formatting expressions a simulator writes work and keep ``name``."""
    assert type(error.code) is str, repr(error.code)
    for line in ["%s: %s" % (error.code, error), u"%s: %s" % (error.code, error),
                 "%s (%s)" % (error, error.code), "%s" % error.detail,
                 "%s / %s" % (error.detail, error), "%s" % error, u"%s" % error,
                 str(error), "".join(traceback.format_exception_only(type(error), error))]:
        assert name in as_text(line), repr(line)
    stream = _Lines()
    handler = _Strict(stream)
    logger = logging.getLogger("costrasterkit-checks")
    logger.addHandler(handler)
    logger.propagate = False
    try:
        logger.error("%s (%s)", error, error.code)
        logger.error(u"%s (%s)", error, error.code)
        logger.error("%s: %s", error.code, error.detail)
        try:
            raise error
        except ck.CostRasterError:
            logger.exception("failed: %s", error)
    finally:
        logger.removeHandler(handler)
    assert len(stream.lines) >= 4 and all(name in as_text(line) for line in stream.lines), \
        stream.lines


def check_unicode_raster_name_and_detail(urls):
    error = raises(ck.RasterNotFound, ck.costRaster, GOTEBORG, 90, 12.5, urls["server"])
    assert GOTEBORG in error.detail and error.code == "raster_not_found", error.detail
    assert_mixes(error, GOTEBORG)
    assert type(error.url) is str and "g%C3%B6teborg" in error.url, error.url
    if ck.PY2:  # a UTF-8 byte string, as a 2.7 source file with a coding line has it
        again = raises(ck.RasterNotFound, ck.costRaster, GOTEBORG.encode("utf-8"), 90, 12.5,
                       urls["server"])
        assert again.detail == error.detail, (again.detail, error.detail)
    odd = raises(ck.InvalidRequest, ck.Client(urls["server"]).resistance, "corridor",
                 centre(0, 5), centre(7, 5), 60, 4, path=u"\u00f6kv\u00e4g")
    assert_mixes(odd, u"\u00f6kv\u00e4g")
    url, _ = flaky(urls, "422-9")
    assert_mixes(raises(ck.InvalidRequest, ck.Client(url).healthz), GOTEBORG)
    busy, _ = flaky(urls, "503-9-1")
    assert_mixes(raises(ck.ServiceBusy, ck.Client(busy).healthz), "waiting")
    assert_mixes(ck.ServiceBusy(503, "overloaded", u"k\u00f6n full", urls["server"],
                                retry_after=1), u"k\u00f6n")


def check_answers_text_is_native_when_ascii(urls):
    corridor = ck.Client(urls["server"]).raster("corridor")
    assert type(corridor["name"]) is str and type(corridor["crs"]) is str, corridor
    assert all(type(k) is str for k in corridor), corridor
    line = "%s" % corridor["name"] + u"\u00e5"
    assert line == u"corridor\u00e5"
    answer = ck.Client(urls["server"]).resistance("corridor", centre(0, 5), centre(7, 5), 1, 4)
    assert type(answer["path"]) is str, answer


# -- issue 14: arguments are checked before anything is sent ---------------------------


def local(kind, call, *args, **kwargs):
    """``call`` raises ``kind`` without asking the service (none listens at its URL)."""
    error = raises(kind, call, *args, **kwargs)
    assert not isinstance(error, ck.CostRasterError), repr(error)
    return error


def check_costraster_arguments_checked_at_construction(urls):
    at = urls["refused"]  # a request would raise ServiceUnavailable instead
    nan, inf = float("nan"), float("inf")
    for epsilon, kind in [("x", TypeError), (None, TypeError), (True, TypeError),
                          ((1, 2), TypeError), (-1, ValueError), (nan, ValueError),
                          (inf, ValueError)]:
        error = local(kind, ck.costRaster, "corridor", 90, epsilon, at)
        assert "epsilon" in str(error), str(error)
    for max_cost, kind in [(True, TypeError), ("90", TypeError), (nan, ValueError),
                           (0, ValueError), (-90, ValueError)]:
        assert "maxCost" in str(local(kind, ck.costRaster, "corridor", max_cost, 12.5, at))
    local(TypeError, ck.costRaster, None, 90, 12.5, at)
    local(TypeError, ck.costRaster, 42, 90, 12.5, at)
    local(ValueError, ck.costRaster, "", 90, 12.5, at)
    local(ValueError, ck.costRaster, "C:\\geodata\\", 90, 12.5, at)
    local(ValueError, ck.costRaster, "corridor", 90, 12.5, at, coordinates="lonlat")
    local(ValueError, ck.costRaster, "corridor", 90, 12.5, at, timeout=-1)
    local(ValueError, ck.costRaster, "corridor", 90, 12.5, at, retries=-1)
    local(TypeError, ck.costRaster, "corridor", 90, 12.5, at, retries=1.5)
    local(TypeError, ck.Client, at, retries=True)
    local(ValueError, ck.Client, at, backoff_s=nan)
    local(ValueError, ck.Client, at, max_wait_s=-1)
    local(TypeError, ck.Client, 8000)
    assert ck.costRaster("corridor", 90.0, 0, urls["server"]).epsilon == 0.0


def check_costraster_arguments_checked_per_call(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, urls["server"])
    terrain.client = ck.Client(urls["refused"])  # from now on, a request would fail
    a, b = centre(0, 5), centre(7, 5)
    nan = float("nan")
    bad_points = [((1, 2, 3), TypeError), ((1,), TypeError), ("ab", TypeError),
                  ({1: 2, 3: 4}, TypeError), (None, TypeError), (7, TypeError),
                  ((True, 2), TypeError), (("1", "2"), TypeError), ((nan, 2), ValueError),
                  ((1, float("inf")), ValueError)]
    for point, kind in bad_points:
        local(kind, terrain.timesliceResistance, point, b, 60, 4)
        local(kind, terrain.timesliceResistance, a, point, 60, 4)
        local(kind, terrain.shortest_path_waypoints, point, b)
        local(kind, terrain.alternative_routes, a, point, 2)
        local(kind, terrain.concealed_waypoints, point, b, [OBSERVER])
        local(kind, terrain.check_path, [a, point])
        local(kind, terrain.timeslicesResistance, [(a, b, 60, 4), (point, b, 60, 4)])
    for time_s, speed, kind in [(60, True, TypeError), (60, "4", TypeError),
                                (60, None, TypeError), (60, 0, ValueError),
                                (60, -4, ValueError), (60, nan, ValueError),
                                (True, 4, TypeError), ("60", 4, TypeError),
                                (0, 4, ValueError), (nan, 4, ValueError)]:
        local(kind, terrain.timesliceResistance, a, b, time_s, speed)
        error = local(kind, terrain.timeslicesResistance, [(a, b, 60, 4), (a, b, time_s, speed)])
        assert "queries[1]" in str(error), str(error)
    local(TypeError, terrain.timesliceResistance, a, b, 60, 4, shpath="yes")
    local(TypeError, terrain.timesliceResistance, a, b, 60, 4, neighbours=16.0)
    local(TypeError, terrain.timesliceResistance, a, b, 60, 4, slope_distance="yes")
    local(ValueError, terrain.timesliceResistance, a, b, 60, 4, coordinates="lonlat")
    for k, kind in [(0, ValueError), (-1, ValueError), (2.5, TypeError), (True, TypeError),
                    ("2", TypeError)]:
        local(kind, terrain.alternative_routes, a, b, k)
    local(ValueError, terrain.concealed_waypoints, a, b, [OBSERVER], exposureWeight=-1)
    local(ValueError, terrain.concealed_waypoints, a, b, [])
    local(TypeError, terrain.concealed_waypoints, a, b, [OBSERVER], slope_distance=1.5)
    local(ValueError, terrain.check_path, [a, b], 0)
    local(TypeError, terrain.check_path, [a, b], True)
    local(TypeError, terrain.check_path, "ab")
    for steps in ["abc", None, [(a, b, 60)], [(a, b, 60, 4, 1)], [a]]:
        local(TypeError, terrain.timeslicesResistance, steps)


def check_client_arguments_checked_per_call(urls):
    client = ck.Client(urls["refused"])
    a, b = centre(0, 5), centre(7, 5)
    nan = float("nan")
    local(TypeError, client.raster, None)
    local(ValueError, client.raster, "")
    local(TypeError, client.resistance, a, a, b, 60, 4)  # the raster name forgotten
    local(TypeError, client.resistance, "corridor", a, b, 60, 4, then=[(1, 2, 3)])
    local(TypeError, client.resistance, "corridor", a, b, 60, 4, then=a)
    local(TypeError, client.resistance, "corridor", a, b, 60, 4, corner_cutting="no")
    local(TypeError, client.resistance, "corridor", a, b, 60, 4, path=5)
    local(TypeError, client.resistance, "corridor", a, b, 60, 4, crs=3006)
    local(TypeError, client.resistance, "corridor", a, b, 60, 4, neighbours=True)
    local(ValueError, client.route, "corridor", a, b, max_speed_mps=0)
    local(ValueError, client.route, "corridor", a, b, alternatives=0)
    local(TypeError, client.route, "corridor", a, b, alternatives=2.0)
    local(ValueError, client.route, "corridor", a, b, max_stretch=nan)
    local(ValueError, client.route, "corridor", a, b, corridor_cells=-1)
    local(TypeError, client.route, "corridor", (1, 2, 3), b)
    local(ValueError, client.waypoints, "corridor", a, b, epsilon_m=-1)
    local(TypeError, client.waypoints, "corridor", a, b, slope_distance="true")
    local(ValueError, client.path_check, "corridor", [a, b], nan)
    local(TypeError, client.path_check, "corridor", [a, (1,)], 2)
    local(TypeError, client.line, "corridor", a, (1, 2, 3))
    local(TypeError, client.cost_distance, "corridor", [(0,)])
    local(TypeError, client.cost_distance, "corridor", "ab")
    local(ValueError, client.cost_distance, "corridor", [a], max_cost_m=-5)
    local(ValueError, client.isochrone, "corridor", a, 2, [60, -1])
    local(TypeError, client.isochrone, "corridor", a, 2, 60)
    local(TypeError, client.isochrone, "corridor", a, True, [60])
    local(TypeError, client.isochrone, "corridor", a, 2, [60], coordinates=1)
    local(ValueError, client.isochrone, "corridor", a, 2, [60], generalize_m=-1)
    local(ValueError, client.viewshed, "corridor", [{"point": a, "range_m": 0}])
    local(TypeError, client.viewshed, "corridor", [(1, 2, 3)])
    local(ValueError, client.concealed_route, "corridor", a, b, [a], exposure_weight=nan)
    good = {"start": a, "destination": b, "time_step_s": 60, "max_speed_mps": 4}
    local(TypeError, client.resistance_batch, "corridor", good)
    local(TypeError, client.resistance_batch, "corridor", [good, (a, b, 60, 4)])
    error = local(TypeError, client.resistance_batch, "corridor",
                  [good, dict(good, speed=4)])
    assert "queries[1]" in str(error) and "speed" in str(error), str(error)
    missing = dict(good)
    del missing["max_speed_mps"]
    assert "max_speed_mps" in str(local(TypeError, client.resistance_batch, "corridor",
                                        [missing]))
    local(ValueError, client.resistance_batch, "corridor", [dict(good, time_step_s=-1)])
    local(TypeError, client.resistance_batch, "corridor", [good], neighbours="16")


# -- issue 14: the batch, pixel way points in one request, the missing pieces ----------


def check_resistance_batch(urls):
    client = ck.Client(urls["server"])
    steps = [(centre(6, 2), centre(10, 2), 60, 4, "straight"),
             ((0, 0), centre(1, 1), 60, 4, None),             # outside the raster
             (centre(0, 5), centre(7, 5), 1, 4, None),
             (centre(0, 5), centre(8, 2), 60, 4, None),       # into the NO-GO wall
             (centre(0, 5), centre(7, 5), 2e6, 4, None),      # refused by the service
             (centre(6, 2), centre(10, 2), 60, 2, None)]
    queries = [{"start": s, "destination": d, "time_step_s": t, "max_speed_mps": v,
                "path": p} for s, d, t, v, p in steps]
    results = client.resistance_batch("corridor", queries)
    assert len(results) == len(steps), results
    kinds = [type(r) for r in results]
    assert kinds == [dict, ck.PointOutsideRaster, dict, ck.EndpointNoGo, ck.InvalidRequest,
                     dict], kinds
    for i in (0, 2, 5):
        s, d, t, v, p = steps[i]
        single = client.resistance("corridor", s, d, t, v, path=p)
        assert results[i]["ok"] is True, results[i]
        assert dict((k, x) for k, x in results[i].items() if k != "ok") == single, i
    for i in (1, 3, 4):
        error = results[i]
        assert error.index == i and error.status is None and type(error.code) is str, error
        assert "queries[%d]" % i in str(error) and error.detail in str(error), str(error)
    assert "start" in results[1].detail and "time_step_s" in results[4].detail
    pixel = client.resistance_batch("corridor", [
        {"start": (6, 2), "destination": (10, 2), "time_step_s": 60, "max_speed_mps": 4},
        {"start": centre(6, 2), "destination": centre(10, 2), "time_step_s": 60,
         "max_speed_mps": 4, "crs": None}], path="straight", crs="pixel", neighbours=16)
    assert len(pixel) == 2, pixel
    for r in pixel:
        close(r["resistance"], WALL)
    assert [r["neighbours"] for r in pixel] == [16, 16], pixel
    assert client.resistance_batch("corridor", []) == []
    raises(ck.RasterNotFound, client.resistance_batch, "nope", queries)


def check_costraster_timeslices_resistance(urls):
    url, key = flaky(urls, "proxy-0")
    terrain = ck.costRaster("corridor", 90, 12.5, url, coordinates="pixel")
    steps = [((6, 2), (10, 2), 60, 4), ((0, 0), (99, 0), 60, 4), ((0, 5), (7, 5), 1, 4)]
    got = terrain.timeslicesResistance(steps, shpath=False)
    assert served(urls, key) == 2, served(urls, key)  # the constructor's and the batch's
    assert type(got[0]) is float and type(got[2]) is float, got
    close(got[0], WALL)
    assert got[2] == 0.0 and isinstance(got[1], ck.PointOutsideRaster), got
    assert got[1].index == 1 and "pixel" in got[1].detail, got[1].detail
    singles = [terrain.timesliceResistance(*steps[i]) for i in (0, 2)]
    assert terrain.timeslicesResistance([steps[0], steps[2]]) == singles
    assert terrain.timeslicesResistance([]) == []
    in_map = ck.costRaster("corridor", 90, 12.5, urls["server"])
    close(in_map.timeslicesResistance([(centre(6, 2), centre(10, 2), 60, 4)],
                                      shpath=False)[0], WALL)


def cells_by_the_service(urls, points, raster="corridor"):
    """``(col, row)`` of each map point, asked of the service (the old way)."""
    client = ck.Client(urls["server"])
    cells = [client.line(raster, p, p)["start_cell"] for p in points]
    return [(c["col"], c["row"]) for c in cells]


def check_pixel_waypoints_take_one_request(urls):
    url, key = flaky(urls, "proxy-0")
    terrain = ck.costRaster("corridor", 90, 0.0, url, coordinates="pixel")
    assert served(urls, key) == 1
    cells = terrain.shortest_path_waypoints((0, 0), (11, 9), neighbours=16)
    assert served(urls, key) == 2 and len(cells) >= 3, cells
    in_map = ck.costRaster("corridor", 90, 0.0, urls["server"])
    points = in_map.shortest_path_waypoints(centre(0, 0), centre(11, 9), neighbours=16)
    assert cells == cells_by_the_service(urls, points), (cells, points)
    assert all(type(c) is int for cell in cells for c in cell), cells
    routes = terrain.alternative_routes((6, 2), (10, 2), 3)
    assert served(urls, key) == 3 and routes[0][0] == (6, 2), routes
    assert routes == [cells_by_the_service(urls, r) for r in
                      in_map.alternative_routes(centre(6, 2), centre(10, 2), 3)], routes
    hidden = terrain.concealed_waypoints((0, 1), (7, 1), [OBSERVER])
    assert served(urls, key) == 4 and hidden[0] == (0, 1) and hidden[-1] == (7, 1), hidden
    oblong = ck.costRaster("oblong", 90, 0.0, urls["server"])  # 10 m x 20 m cells
    points = oblong.shortest_path_waypoints((0, 0), (5, 3), coordinates="pixel")
    assert points[0] == (0, 0) and points[-1] == (5, 3), points
    assert points == cells_by_the_service(urls, oblong.shortest_path_waypoints(
        (X0 + 5, Y0 - 10), (X0 + 55, Y0 - 70)), "oblong"), points


def check_costraster_neighbours_and_slope_distance(urls):
    terrain = ck.costRaster("corridor", 90, 12.5, urls["server"])
    client = terrain.client
    a, b = centre(0, 0), centre(11, 9)
    for options in ({"neighbours": 16}, {"slope_distance": True}):
        want = client.resistance("corridor", a, b, 30, 1, **options)["resistance"]
        assert terrain.timesliceResistance(a, b, 30, 1, **options) == want, options
        want = client.waypoints("corridor", a, b, epsilon_m=12.5, **options)["waypoints"]
        assert terrain.shortest_path_waypoints(a, b, **options) == [tuple(p) for p in want]
        assert terrain.alternative_routes(a, b, 1, **options)[0] == [tuple(p) for p in want]
        assert terrain.timeslicesResistance([(a, b, 30, 1)], **options) == [
            terrain.timesliceResistance(a, b, 30, 1, **options)]
    flat = terrain.timesliceResistance(a, b, 30, 1)
    assert terrain.timesliceResistance(a, b, 30, 1, neighbours=16) != flat
    steep = terrain.concealed_waypoints(centre(0, 1), centre(7, 1), [centre(4, 0)],
                                        slope_distance=True)
    assert steep[0] == centre(0, 1), steep
    walled = ck.costRaster("walled", 90, 12.5, urls["server"], coordinates="pixel")
    raises(ck.NoElevation, walled.timesliceResistance, (0, 0), (2, 2), 60, 4,
           slope_distance=True)
    raises(ck.NoElevation, walled.shortest_path_waypoints, (0, 0), (2, 2), slope_distance=True)
    raises(ck.InvalidRequest, walled.timesliceResistance, (0, 0), (2, 2), 60, 4,
           neighbours=12)


def check_isochrone_coordinates(urls):
    client = ck.Client(urls["server"])
    in_map = client.isochrone("corridor", centre(0, 5), 2.0, [40], coordinates="map")
    assert in_map["coordinates"] == "map", in_map
    ring = in_map["features"][0]["geometry"]["coordinates"][0]
    assert all(X0 <= x <= X0 + 120 and Y0 - 100 <= y <= Y0 for x, y in ring), ring
    lonlat = client.isochrone("corridor", centre(0, 5), 2.0, [40])
    assert lonlat["coordinates"] == "lonlat", lonlat
    assert all(-180 <= x <= 180 for x, _ in lonlat["features"][0]["geometry"]
               ["coordinates"][0])
    raises(ck.InvalidRequest, client.isochrone, "corridor", centre(0, 5), 2.0, [40],
           coordinates="pixel")


def check_exported_names(urls):
    for name in ck.__all__:
        assert hasattr(ck, name), name
    assert ck.__all__ == sorted(ck.__all__), ck.__all__
    for name in ("NoElevation", "ServiceBusy", "ConnectionDropped", "ServiceTimeout"):
        assert name in ck.__all__ and name in ck.__doc__, name
        assert issubclass(getattr(ck, name), ck.CostRasterError), name
    assert issubclass(ck.ServiceBusy, ck.ServiceUnavailable)
    assert issubclass(ck.ServiceBusy, ck.APIError)
    assert issubclass(ck.ConnectionDropped, ck.ServiceUnavailable)
    assert not issubclass(ck.ConnectionDropped, ck.BadResponse)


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


def seen_headers(urls, key):
    """The headers of the last request the flaky server saw for ``key`` (lower-case)."""
    opener = build_opener(ProxyHandler({}))
    raw = opener.open(urls["flaky"] + "/headers/" + key, timeout=10).read()
    return json.loads(raw.decode("utf-8"))


def check_resistance_sends_the_route_key(urls):
    dest = centre(11, 5)
    want = "corridor/600115,6699945"
    assert want == "corridor/%.15g,%.15g" % dest
    url, key = flaky(urls, "proxy-0")
    ck.Client(url).resistance("corridor", centre(0, 5), dest, 5, 4)
    assert seen_headers(urls, key)["x-costrasterkit-route-key"] == want
    url, key = flaky(urls, "proxy-0")
    terrain = ck.costRaster("corridor", 90, 0, url=url)
    terrain.timesliceResistance(centre(0, 5), (600115, 6699945), 5, 4)  # ints: same key
    assert seen_headers(urls, key)["x-costrasterkit-route-key"] == want
    url, key = flaky(urls, "proxy-0")
    ck.Client(url).route("corridor", centre(0, 5), dest)
    assert "x-costrasterkit-route-key" not in seen_headers(urls, key)


def check_token_is_sent_as_a_bearer_header(urls):
    url, key = flaky(urls, "proxy-0")
    ck.Client(url, token="abc").healthz()
    assert seen_headers(urls, key)["authorization"] == "Bearer abc"
    saved = os.environ.pop(ck.TOKEN_ENV, None)
    try:
        url, key = flaky(urls, "proxy-0")
        ck.Client(url).healthz()
        assert "authorization" not in seen_headers(urls, key)
        os.environ[ck.TOKEN_ENV] = "from-env"
        url, key = flaky(urls, "proxy-0")
        ck.Client(url).healthz()
        assert seen_headers(urls, key)["authorization"] == "Bearer from-env"
        assert "from-env" not in repr(ck.Client(url))
    finally:
        os.environ.pop(ck.TOKEN_ENV, None)
        if saved is not None:
            os.environ[ck.TOKEN_ENV] = saved
    raises(TypeError, ck.Client, url, token=42)
    raises(TypeError, ck.Client, url, token=" ")


def check_token_opens_a_secured_service(urls):
    refused = raises(ck.APIError, ck.Client(urls["secured"]).raster, "corridor")
    assert refused.status == 401 and refused.code == "unauthorized", refused
    client = ck.Client(urls["secured"], token=TOKEN)
    assert client.raster("corridor")["name"] == "corridor"
    terrain = ck.costRaster("corridor", 90, 0, url=urls["secured"], token=TOKEN)
    resistance = terrain.timesliceResistance(centre(0, 5), centre(11, 5), 5, 4)
    assert 0 <= resistance <= 1, resistance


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
