"""Slope-true distance from exact points, through a real uvicorn: route, way points,
resistance (single, batch, ``then``) x 8/16 neighbours x corner cutting x alternatives x
snap, held to the plain reference (a Dijkstra over the centres and the two points, its
pieces integrated numerically over the ground, :mod:`service.engine.reference_slope`).
"""

from __future__ import annotations

import itertools
import math

import httpx
import numpy as np
import pytest
from conftest import ORIGIN, Server, write_raster

from service.config import Settings
from service.engine.reference_slope import (
    plain_piece,
    reference_slope_length,
    reference_slope_route,
)

X0, Y0 = ORIGIN
RES = 10.0
SAMPLING = (RES, RES)
ROWS, COLS = 9, 11
NAME = "hills"
START = [X0 + 13.7, Y0 - 16.2]  # anywhere in cell (1, 1)
DEST = [X0 + 97.0, Y0 - 72.5]  # on a cell edge (row line)
WET = [X0 + 55.0, Y0 - 45.0]  # in the pond: snapped
ON_CORNER = [X0 + 30.0, Y0 - 60.0]  # a grid corner (on both diagonals of its square)
SPEED = 1.5

COMBINATIONS = list(itertools.product([8, 16], [False, True]))
IDS = [f"n{n}-{'cut' if c else 'nocut'}" for n, c in COMBINATIONS]


def values() -> np.ndarray:
    rng = np.random.default_rng(12)
    v = rng.integers(0, 61, (ROWS, COLS)).astype(np.uint8)
    for r in range(1, ROWS - 1):  # a diagonal NO-GO chain with a gap
        if r != 4:
            v[r, r + 1] = 90
    v[4:6, 5:6] = 90  # the pond
    return v


def heights() -> np.ndarray:
    rng = np.random.default_rng(5)
    z = rng.normal(0.0, 4.0, (ROWS, COLS)).astype(np.float32)
    z[2, 3] = 40.0  # a steep knob
    z[7, 9] = np.nan  # unknown: its patches are level
    return z


def slowness() -> np.ndarray:
    v = values().astype(np.float64)
    with np.errstate(divide="ignore"):
        s = 1.0 / (1.0 - v / 90.0)
    s[v >= 90] = np.inf
    return s


def centre(point) -> tuple[float, float]:
    return ((Y0 - point[1]) / RES - 0.5, (point[0] - X0) / RES - 0.5)


def to_centres(path) -> list[tuple[float, float]]:
    return [centre(p) for p in path]


def reference(p, q, neighbours, cut) -> float:
    return reference_slope_route(
        slowness(), heights(), centre(p), centre(q), SAMPLING, cut, neighbours
    )


def line_cost(path, neighbours) -> float:
    pts = to_centres(path)
    s, z = slowness(), heights()
    return sum(plain_piece(a, b, s, z, SAMPLING, neighbours) for a, b in zip(pts, pts[1:]))


@pytest.fixture(scope="module")
def hills(tmp_path_factory):
    folder = tmp_path_factory.mktemp("slope") / "rasters"
    folder.mkdir()
    write_raster(folder / f"{NAME}.tif", values())
    write_raster(folder / f"{NAME}.elevation.tif", heights())
    with Server(Settings(rasters=folder)) as s, httpx.Client(base_url=s.url, timeout=60) as c:
        yield c


def ok(resp) -> dict:
    assert resp.status_code == 200, resp.text
    return resp.json()


def options(neighbours, cut) -> dict:
    return {"neighbours": neighbours, "slope_distance": True, "corner_cutting": cut}


@pytest.mark.parametrize(("neighbours", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("alternatives", [1, 3])
@pytest.mark.parametrize("snap", [False, True], ids=["exact", "snapped"])
@pytest.mark.parametrize("endpoint", ["route", "waypoints"])
def test_route_and_waypoints(hills, endpoint, snap, alternatives, neighbours, cut):
    body = {
        "start": START,
        "destination": WET if snap else DEST,
        "max_speed_mps": SPEED,
        "alternatives": alternatives,
        "max_stretch": 2.0,
        "max_shared": 0.9,
        "snap": snap,
        **options(neighbours, cut),
    }
    answer = ok(hills.post(f"/rasters/{NAME}/{endpoint}", json=body))
    assert answer["slope_distance"] is True and answer["neighbours"] == neighbours
    dest = answer["snapped_destination"]["point"] if snap else DEST
    want = reference(START, dest, neighbours, cut)
    assert answer["cost_m"] == pytest.approx(want, rel=1e-9)
    assert answer["travel_time_s"] == pytest.approx(want / SPEED, rel=1e-9)
    key = "path" if endpoint == "route" else "waypoints"
    assert answer[key][0] == pytest.approx(START, abs=1e-6)
    assert answer[key][-1] == pytest.approx(dest, abs=1e-6)
    routes = answer.get("alternatives", [answer])
    for rank, other in enumerate(routes):
        assert other["cost_m"] >= want * (1 - 1e-9)
        if endpoint == "route":  # every vertex listed: cost and 3-D length are its own
            path = other["path"]
            assert other["cost_m"] == pytest.approx(line_cost(path, neighbours), rel=1e-9)
            length = reference_slope_length(to_centres(path), heights(), SAMPLING, neighbours)
            assert other["length_m"] == pytest.approx(length, rel=1e-9)
        if rank == 0:
            assert other["cost_m"] == pytest.approx(want, rel=1e-9)


def resistance(client, how, body) -> dict:
    if how == "batch":
        answer = ok(client.post(f"/rasters/{NAME}/resistance/batch", json={"queries": [body]}))
        result = answer["results"][0]
        assert result["ok"] is True, result
        return result
    return ok(client.post(f"/rasters/{NAME}/resistance", json=body))


@pytest.mark.parametrize(("neighbours", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("how", ["single", "batch", "then"])
@pytest.mark.parametrize("snap", [False, True], ids=["exact", "snapped"])
def test_resistance_arrives_in_the_routes_time(hills, how, snap, neighbours, cut):
    dest = WET if snap else DEST
    body = {
        "start": START,
        "destination": dest,
        "time_step_s": 100_000,
        "max_speed_mps": SPEED,
        "snap": snap,
        **options(neighbours, cut),
    }
    legs = [(START, dest)]
    if how == "then":
        body["then"] = [ON_CORNER]
        legs.append((None, ON_CORNER))
    answer = resistance(hills, how, body)
    assert answer["reached_destination"] is True
    seconds, walked, here = 0.0, 0.0, START
    for a, b in legs:
        a = here if a is None else a
        route = {"start": a, "destination": b, "max_speed_mps": SPEED, "snap": snap}
        found = ok(hills.post(f"/rasters/{NAME}/route", json={**route, **options(neighbours, cut)}))
        seconds += found["travel_time_s"]
        walked += found["length_m"]
        here = found["path"][-1]
        if snap and b == dest:
            assert found["snapped_destination"] is not None
        assert found["cost_m"] == pytest.approx(reference(a, here, neighbours, cut), rel=1e-9)
    assert answer["time_s"] == pytest.approx(seconds, rel=1e-9)
    assert answer["distance_m"] == pytest.approx(walked, rel=1e-9)


def _walked_length(path, position, neighbours) -> float:
    """3-D length (quadrature) of the route's polyline from its start to ``position``."""
    pts = to_centres(path)
    x = centre(position)
    for i, (a, b) in enumerate(zip(pts, pts[1:])):
        d = (b[0] - a[0], b[1] - a[1])
        n = math.hypot(*d)
        t = ((x[0] - a[0]) * d[0] + (x[1] - a[1]) * d[1]) / (n * n) if n else 0.0
        off = abs((x[0] - a[0]) * d[1] - (x[1] - a[1]) * d[0]) / n if n else math.inf
        if off < 1e-7 and -1e-9 <= t <= 1 + 1e-9:
            return reference_slope_length([*pts[: i + 1], x], heights(), SAMPLING, neighbours)
    raise AssertionError(f"position {position} is not on the route's polyline")


@pytest.mark.parametrize(("neighbours", "cut"), COMBINATIONS, ids=IDS)
@pytest.mark.parametrize("step", [7.0, 23.0, 61.0])
@pytest.mark.parametrize("how", ["single", "batch"])
def test_stepping_is_additive_from_exact_points(hills, how, step, neighbours, cut):
    """T then T from the returned position equals 2T (the route from there being the rest
    of the same one); ``distance_m`` is the 3-D length of the polyline walked."""
    base = {"destination": DEST, "max_speed_mps": SPEED, **options(neighbours, cut)}
    route = ok(hills.post(f"/rasters/{NAME}/route", json={"start": START, **base}))
    once = resistance(hills, how, {"start": START, "time_step_s": 2 * step, **base})
    first = resistance(hills, how, {"start": START, "time_step_s": step, **base})
    assert not first["reached_destination"]
    for answer in (once, first):
        walked = _walked_length(route["path"], answer["position"], neighbours)
        assert answer["distance_m"] == pytest.approx(walked, rel=1e-9)
    again = ok(hills.post(f"/rasters/{NAME}/route", json={"start": first["position"], **base}))
    rest = route["cost_m"] - first["time_s"] * SPEED
    assert again["cost_m"] == pytest.approx(rest, rel=1e-9)
    second = resistance(hills, how, {"start": first["position"], "time_step_s": step, **base})
    assert first["distance_m"] + second["distance_m"] == pytest.approx(once["distance_m"], rel=1e-6)
    assert second["position"] == pytest.approx(once["position"], rel=1e-6, abs=1e-6)


def test_readme_slope_examples(default_server):
    """The README's slope-true figures on Göteborg: the centre-to-centre route (unchanged
    by routes from points) and two 60 s steps from exact points adding up to one of 120 s."""
    with httpx.Client(base_url=default_server.url, timeout=120) as api:
        centres = {"start": [314575, 6405775], "destination": [319575, 6395775]}
        route = ok(api.post("/rasters/goteborg/route", json={**centres, "slope_distance": True}))
        assert (round(route["cost_m"], 2), round(route["length_m"], 2)) == (12356.10, 12079.87)
        body = {
            "start": [314560, 6405790],
            "destination": [319590, 6395760],
            "time_step_s": 60,
            "max_speed_mps": 4,
            "slope_distance": True,
        }
        first = ok(api.post("/rasters/goteborg/resistance", json=body))
        assert first["distance_m"] == pytest.approx(233.2011, abs=1e-4)
        assert first["position"] == pytest.approx([314724.7078, 6405625.2921], abs=1e-4)
        second = ok(
            api.post("/rasters/goteborg/resistance", json={**body, "start": first["position"]})
        )
        assert second["distance_m"] == pytest.approx(236.1225, abs=1e-4)
        assert second["position"] == pytest.approx([314856.2446, 6405443.7553], abs=1e-4)
        once = ok(api.post("/rasters/goteborg/resistance", json={**body, "time_step_s": 120}))
        assert once["distance_m"] == pytest.approx(469.3237, abs=1e-4)
        assert once["distance_m"] == pytest.approx(
            first["distance_m"] + second["distance_m"], rel=1e-9
        )
        assert once["position"] == pytest.approx(second["position"], abs=1e-6)
