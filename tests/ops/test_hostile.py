"""Hostile inputs to the operations (service.ops): every answer defined, none a crash.

Points on edges and corners, 1 x 1 and 1 x N rasters, all NO-GO, huge and tiny cells,
non-square pixels, south-up grids; rotated grids are refused at load.
"""

from __future__ import annotations

import math

import calls as queries
import numpy as np
import pytest
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rasterio.crs import CRS

from service.engine.reference import reference_least_cost
from service.engine.reference_points import reference_point_route
from service.errors import (
    CostRasterKitError,
    EndpointNoGo,
    NoRoute,
    PointOutsideRaster,
    RasterLoadError,
)
from service.raster.files import load_raster
from service.raster.memory import CostRaster
from tests.conftest import write_raster

CRS_3006 = CRS.from_epsg(3006)


def raster_of(values, res=(10.0, 10.0), south_up=False) -> CostRaster:
    values = np.asarray(values, dtype=np.uint8)
    rows = values.shape[0]
    if south_up:
        transform = Affine(res[0], 0, 500_000, 0, res[1], 6_000_000)
    else:
        transform = Affine(res[0], 0, 500_000, 0, -res[1], 6_000_000 + rows * res[1])
    return CostRaster(name="h", values=values, transform=transform, crs=CRS_3006, max_cost=90)


def corners(r: CostRaster) -> list[list[float]]:
    minx, miny, maxx, maxy = r.bounds
    return [[minx, miny], [minx, maxy], [maxx, miny], [maxx, maxy]]


def ask_everything(r: CostRaster, a, b, crs=None) -> list:
    """Every query kind for one pair: each returns a dict or raises a domain error."""
    out = []
    calls = [
        lambda: queries.line(r, a, b, crs=crs),
        lambda: queries.route(r, a, b, crs=crs, max_speed_mps=3.0),
        lambda: queries.route(r, a, b, crs=crs, corner_cutting=True, geojson=True),
        lambda: queries.waypoints(r, a, b, crs=crs, epsilon_m=0.0),
        lambda: queries.resistance(r, a, b, crs=crs, time_step_s=60, max_speed_mps=4),
        lambda: queries.resistance(
            r, a, b, crs=crs, time_step_s=60, max_speed_mps=4, path="straight"
        ),
    ]
    for call in calls:
        try:
            out.append(call())
        except CostRasterKitError as exc:
            assert exc.code and exc.detail
            out.append(exc)
    return out


def finite_numbers(obj) -> None:
    """No NaN or inf anywhere in an answer (JSON could not carry it)."""
    if isinstance(obj, dict):
        for value in obj.values():
            finite_numbers(value)
    elif isinstance(obj, list | tuple):
        for value in obj:
            finite_numbers(value)
    elif isinstance(obj, float):
        assert math.isfinite(obj), obj


@pytest.mark.parametrize("res", [(1e-3, 1e-3), (10.0, 10.0), (1e5, 1e5), (0.5, 200.0)])
@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (7, 1), (3, 3)])
def test_corners_of_small_rasters(res, shape):
    r = raster_of(np.full(shape, 30), res)
    for a in corners(r):
        for b in corners(r):
            for answer in ask_everything(r, a, b):
                assert isinstance(answer, dict), answer
                finite_numbers(answer)


def test_one_by_one_raster():
    r = raster_of([[45]])
    answer = queries.resistance(
        r, [500_005, 6_000_005], [500_005, 6_000_005], time_step_s=60, max_speed_mps=2
    )
    assert answer["speed_factor"] == pytest.approx(0.5) and answer["reached_destination"]
    # Corner to corner: the cell's diagonal at slowness 2 (r = 1/2).
    corner = queries.route(r, [500_000, 6_000_000], [500_010, 6_000_010])
    assert corner["cost_m"] == pytest.approx(2 * math.hypot(10, 10), rel=1e-12)


def test_all_no_go():
    r = raster_of(np.full((4, 5), 90))
    a, b = [500_001, 6_000_001], [500_049, 6_000_039]
    with pytest.raises(EndpointNoGo):
        queries.route(r, a, b)
    step = queries.resistance(r, a, b, time_step_s=60, max_speed_mps=4)
    assert step["resistance"] == 1.0 and step["blocked"]
    assert queries.line(r, a, b)["passable"] is False


def test_just_outside_is_refused():
    r = raster_of(np.zeros((3, 3)))
    minx, miny, maxx, maxy = r.bounds
    for point in ([minx - 1e-6, miny + 1], [maxx + 1e-3, miny + 1], [minx + 1, maxy + 1e-3]):
        with pytest.raises(PointOutsideRaster):
            queries.line(r, point, [minx + 1, miny + 1])


def test_south_up_grid_maps_points_the_same_way():
    north = raster_of([[0, 50], [10, 80]])
    south = raster_of([[10, 80], [0, 50]], south_up=True)  # same ground, rows flipped
    a, b = [500_005, 6_000_005], [500_015, 6_000_015]
    assert queries.route(north, a, b)["cost_m"] == pytest.approx(
        queries.route(south, a, b)["cost_m"]
    )


def test_rotated_grids_are_refused(tmp_path):
    path = write_raster(
        tmp_path / "rot.tif", np.zeros((3, 3), np.uint8), transform=Affine(10, 1, 0, 1, -10, 0)
    )
    with pytest.raises(RasterLoadError, match="rotated"):
        load_raster(path)


@st.composite
def hostile(draw):
    rows, cols = draw(st.integers(1, 9)), draw(st.integers(1, 9))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    values = rng.integers(0, 91, size=(rows, cols))
    values[rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.3, 0.7, 1.0]))] = 90
    res = (draw(st.sampled_from([1e-3, 1.0, 25.0, 1e4])), draw(st.sampled_from([1e-3, 1.0, 50.0])))
    r = raster_of(values, res)
    minx, miny, maxx, maxy = r.bounds
    # Points anywhere in the box, edges and corners included, and a little outside.
    fx = st.sampled_from([0.0, 1.0, 0.5, 1e-12, 1 - 1e-12, -0.01, 1.01]) | st.floats(0, 1)
    pick = lambda: [minx + draw(fx) * (maxx - minx), miny + draw(fx) * (maxy - miny)]  # noqa: E731
    return r, pick(), pick()


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hostile())
def test_any_pair_gets_an_answer_or_a_domain_error(case):
    r, a, b = case
    answers = ask_everything(r, a, b)
    for answer in answers:
        if isinstance(answer, dict):
            finite_numbers(answer)
    route = answers[1]
    ends = queries.locate(r, a, b, None) if isinstance(route, dict | NoRoute) else None
    if isinstance(route, dict):  # from the exact points
        expected = reference_point_route(r.slowness, ends.p, ends.q, r.sampling)
        assert route["cost_m"] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    elif isinstance(route, NoRoute):
        assert math.isinf(reference_least_cost(r.slowness, ends.start, ends.dest, r.sampling))
