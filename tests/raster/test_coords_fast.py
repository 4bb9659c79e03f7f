"""A point in the raster's own CRS placed by the compiled call, against the plain one.

``point_position`` takes one numba call for ``crs`` None; the plain
``point_position_reference`` must give the same cell and the same floats, and where it
refuses a point (outside, not finite) the fast one must refuse it with the same words.
Points are drawn where the rules bite: on the outer edges (and a rounding away from
them), on inner cell edges, just outside, far outside, and not finite.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rasterio.crs import CRS

from service.errors import PointOutsideRaster
from service.raster.coords import point_position, point_position_reference
from service.raster.memory import CostRaster


@st.composite
def rasters(draw):
    rows, cols = draw(st.integers(1, 7)), draw(st.integers(1, 7))
    res_x = draw(st.sampled_from([1.0, 2.5, 10.0, 0.1, 1 / 3]))
    res_y = draw(st.sampled_from([res_x, 1.0, 20.0, 0.3]))
    x0 = draw(st.sampled_from([0.0, -50.0, 612345.5, 1e7 + 0.25]))
    y0 = draw(st.sampled_from([0.0, 90.0, 6920000.0, -3.75]))
    values = np.zeros((rows, cols), dtype=np.uint8)
    transform = Affine(res_x, 0.0, x0, 0.0, -res_y, y0)
    return CostRaster("t", values, transform, CRS.from_epsg(3006), 90)


def coordinate(draw, origin, step, size):
    k = draw(st.integers(-2, size + 2))
    edge = origin + k * step
    return draw(
        st.sampled_from(
            [
                edge,
                math.nextafter(edge, math.inf),
                math.nextafter(edge, -math.inf),
                edge + draw(st.floats(0, 1)) * step,
                origin + draw(st.floats(-3 * size, 3 * size, allow_nan=False)) * step,
                draw(st.sampled_from([math.inf, -math.inf, math.nan, 1e300, -1e300])),
            ]
        )
    )


def outcome(fn, raster, point):
    try:
        return fn(raster, point, None, "start")
    except PointOutsideRaster as exc:
        return ("refused", exc.detail)


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rasters(), st.data())
def test_own_crs_points_equal_the_reference(raster, data):
    t = raster.transform
    rows, cols = raster.shape
    point = [coordinate(data.draw, t.c, t.a, cols), coordinate(data.draw, t.f, t.e, rows)]
    fast, plain = (
        outcome(point_position, raster, point),
        outcome(point_position_reference, raster, point),
    )
    assert fast == plain
    if fast[0] != "refused":
        assert all(type(v) is int for v in fast[0]) and all(type(v) is float for v in fast[1])


def test_a_point_outside_is_refused_with_the_reference_words():
    raster = CostRaster(
        "t", np.zeros((3, 4), np.uint8), Affine(10, 0, 0, 0, -10, 30), CRS.from_epsg(3006), 90
    )
    with pytest.raises(PointOutsideRaster, match="start \\[41, 5\\] is outside raster 't'"):
        point_position(raster, [41.0, 5.0], None, "start")
    # The outer corner belongs to the corner cell, and stays on its edge.
    below = math.nextafter(2.5, -math.inf), math.nextafter(3.5, -math.inf)
    assert point_position(raster, [40.0, 0.0], None, "start") == ((2, 3), below)
