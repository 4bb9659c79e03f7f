"""Several legs in one time step (``then``), against a plain loop over the joined leg paths."""

from __future__ import annotations

import numpy as np
import pytest
from calls import resistance_along
from conftest import ORIGIN, write_raster
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.engine.reference_points import reference_walk
from service.errors import EndpointNoGo, PointOutsideRaster
from service.raster.files import load_raster

X0, Y0 = ORIGIN
SHAPE = (9, 12)


@pytest.fixture(scope="module")
def rasters(tmp_path_factory):
    """Open ground of random cost (10 x 20 m cells), and the same with NO-GO cells."""
    folder = tmp_path_factory.mktemp("legs")
    rng = np.random.default_rng(7)
    values = rng.integers(0, 80, SHAPE).astype(np.uint8)
    walled = values.copy()
    walled[rng.random(SHAPE) < 0.15] = 90
    return {
        name: load_raster(write_raster(folder / f"{name}.tif", a, res=(10.0, 20.0)))
        for name, a in (("open", values), ("walled", walled))
    }


def centre(cell):
    row, col = cell
    return (X0 + (col + 0.5) * 10.0, Y0 - (row + 0.5) * 20.0)


def leg_points(raster, a, b, path, cut):
    """The polyline of one leg (centre coordinates): the straight segment, or the route."""
    if path == "straight":
        return [list(map(float, a)), list(map(float, b))]
    return raster.router.path(a, b, cut).polyline.tolist()


def reference(raster, cells, path, cut, vmax, step):
    """``(distance, time, blocked, reached, way points passed)`` by the plain loop."""
    slowness = raster.grid.slowness()
    sampling = raster.sampling
    joined = [list(map(float, cells[0]))]
    for a, b in zip(cells[:-1], cells[1:]):
        joined.extend(leg_points(raster, a, b, path, cut)[1:])
    distance, used, _, blocked, reached = reference_walk(
        joined, slowness, sampling, vmax, step, cut
    )
    passed, prefix = 0, [list(map(float, cells[0]))]
    for a, b in zip(cells[:-1], cells[1:]):
        prefix = prefix + leg_points(raster, a, b, path, cut)[1:]
        if not reference_walk(prefix, slowness, sampling, vmax, step, cut)[4]:
            break
        passed += 1
    return distance, used, blocked, reached, passed


cell = st.tuples(st.integers(0, SHAPE[0] - 1), st.integers(0, SHAPE[1] - 1))


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    points=st.lists(cell, min_size=2, max_size=6),
    step=st.floats(0.0, 900.0),
    vmax=st.sampled_from([0.7, 2.0, 5.0]),
    path=st.sampled_from(["least_cost", "straight"]),
    cut=st.booleans(),
)
def test_multi_leg_step_equals_one_walk_along_the_joined_legs(
    rasters, points, step, vmax, path, cut
):
    raster = rasters["open" if path == "least_cost" else "walled"]
    xy = [centre(p) for p in points]
    got = resistance_along(
        raster,
        xy[0],
        xy[1],
        then=xy[2:],
        time_step_s=step,
        max_speed_mps=vmax,
        path=path,
        corner_cutting=cut,
    )
    distance, used, blocked, reached, passed = reference(raster, points, path, cut, vmax, step)
    assert got["distance_m"] == pytest.approx(distance, rel=1e-9, abs=1e-9)
    assert got["time_s"] == pytest.approx(used, rel=1e-9, abs=1e-9)
    assert (got["blocked"], got["reached_destination"]) == (blocked, reached)
    assert got["waypoints_passed"] == passed
    assert got["waypoints_total"] == len(points) - 1
    if used > 1e-6 and distance > 0:  # below that, distance / time is all rounding
        assert got["speed_factor"] == pytest.approx(distance / used / vmax, rel=1e-9)
        assert got["resistance"] == pytest.approx(1 - distance / used / vmax, rel=1e-9)


def test_without_then_the_answer_is_the_single_leg_answer(rasters):
    from calls import resistance

    raster = rasters["open"]
    a, b = centre((0, 0)), centre((8, 11))
    single = resistance(raster, a, b, time_step_s=60, max_speed_mps=2)
    multi = resistance_along(raster, a, b, time_step_s=60, max_speed_mps=2)
    assert multi == {**single, "waypoints_passed": 0, "waypoints_total": 1}


def test_a_unit_goes_on_past_its_destination_and_back(rasters):
    raster = rasters["open"]
    a, b = centre((4, 0)), centre((4, 11))
    out = resistance_along(raster, a, b, then=[a], time_step_s=1e6, max_speed_mps=2)
    assert (out["waypoints_passed"], out["reached_destination"]) == (2, True)
    assert out["position"] == list(a)
    assert out["destination_cell"]["col"] == 11


def test_bad_later_way_points_are_named(rasters):
    raster = rasters["walled"]
    a, b = centre((0, 0)), centre((0, 1))
    with pytest.raises(PointOutsideRaster, match=r"then\[1\]"):
        resistance_along(raster, a, b, then=[a, (0.0, 0.0)], time_step_s=10, max_speed_mps=1)
    no_go = next(tuple(int(v) for v in c) for c in np.argwhere(raster.no_go))
    start = next(tuple(int(v) for v in c) for c in np.argwhere(~raster.no_go))
    with pytest.raises(EndpointNoGo, match=r"leg 2 \(to then\[0\]\)"):
        resistance_along(
            raster,
            centre(start),
            centre(start),
            then=[centre(no_go)],
            time_step_s=1e6,
            max_speed_mps=1,
        )


def test_way_points_in_the_same_cell_are_passed_even_with_no_time(rasters):
    raster = rasters["open"]
    a = centre((3, 3))
    out = resistance_along(raster, a, a, then=[a, a], time_step_s=0.0, max_speed_mps=1)
    assert (out["waypoints_passed"], out["reached_destination"]) == (3, True)
    b = centre((3, 4))
    out = resistance_along(raster, a, a, then=[b, b], time_step_s=0.0, max_speed_mps=1)
    assert (out["waypoints_passed"], out["reached_destination"]) == (1, False)
    assert out["distance_m"] == 0.0
