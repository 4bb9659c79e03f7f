"""Cost-distance rasters and isochrones: the glue on real GeoTIFFs, and the API on uvicorn."""

from __future__ import annotations

import math

import calls as reach
import httpx
import numpy as np
import pytest
import rasterio
import shapely
from conftest import ORIGIN, Server, served_folder, write_raster
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rasterio.io import MemoryFile
from rasterio.warp import transform as warp

from service.config import Settings
from service.engine.reference import reference_cost_distance
from service.ops.reach import reachable_polygon
from service.raster.files import load_raster

X0, Y0 = ORIGIN


def centre(col, row, res=10.0):
    return [X0 + (col + 0.5) * res, Y0 - (row + 0.5) * res]


def tiff(resp: httpx.Response):
    assert resp.status_code == 200, resp.text
    assert resp.headers["content-type"] == "image/tiff"
    with MemoryFile(resp.content) as memory, memory.open() as src:
        return src.read(1), src.profile, src.tags()


def expected_costs(folder, name, sources, corner_cutting=False):
    raster = load_raster(folder / f"{name}.tif")
    return np.array(
        reference_cost_distance(raster.slowness, sources, raster.sampling, corner_cutting)
    )


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return served_folder(tmp_path_factory.mktemp("reach") / "rasters")


# -- cost distance ---------------------------------------------------------------------


def test_cost_raster_equals_reference(api, folder):
    resp = api.post("/rasters/corridor/cost-distance", json={"sources": [centre(0, 5)]})
    band, profile, tags = tiff(resp)
    expected = expected_costs(folder, "corridor", [(5, 0)])
    assert band.dtype == np.float32 and profile["nodata"] == -1.0
    assert profile["crs"] == "EPSG:3006" and profile["transform"].c == X0
    assert tags["units"] == "GO-equivalent metres"
    assert ((band == -1) == np.isinf(expected)).all()
    finite = np.isfinite(expected)
    np.testing.assert_allclose(band[finite], expected[finite], rtol=1e-6)


def test_several_sources_and_get_form(api, folder):
    body = {"sources": [centre(0, 5), centre(11, 0)], "corner_cutting": True}
    posted, _, _ = tiff(api.post("/rasters/corridor/cost-distance", json=body))
    got, _, _ = tiff(
        api.get(
            "/rasters/corridor/cost-distance",
            params={
                "source": [",".join(map(str, p)) for p in body["sources"]],
                "corner_cutting": "true",
            },
        )
    )
    expected = expected_costs(folder, "corridor", [(5, 0), (0, 11)], corner_cutting=True)
    np.testing.assert_array_equal(posted, got)
    np.testing.assert_allclose(posted, np.where(np.isinf(expected), -1, expected), rtol=1e-6)


def test_direction_raster_points_back_to_the_source(api):
    body = {"sources": [centre(0, 5)], "output": "direction"}
    band, profile, tags = tiff(api.post("/rasters/corridor/cost-distance", json=body))
    assert band.dtype == np.uint8 and profile["nodata"] == 255
    assert "1=E" in tags["direction_codes"]
    assert band[5, 0] == 0 and band[5, 1:].tolist() == [5] * 11  # west along the corridor
    assert (band[:, 8][np.arange(10) != 5] == 255).all()  # the wall


def test_max_cost_crops_and_cuts(api, folder):
    body = {"sources": [centre(0, 5)], "max_cost_m": 45.0}
    band, profile, _ = tiff(api.post("/rasters/corridor/cost-distance", json=body))
    full = expected_costs(folder, "corridor", [(5, 0)])
    # reach: 45 m at slowness 1 is 4.5 cells (+1 margin): rows 0..9, cols 0..6
    assert band.shape == (10, 7) and profile["transform"].c == X0
    window = full[:, :7]
    assert ((band != -1) == (window <= 45.0)).all()
    np.testing.assert_allclose(band[window <= 45.0], window[window <= 45.0], rtol=1e-6)


@pytest.mark.parametrize(
    ("body", "status", "code", "needle"),
    [
        ({"sources": [centre(8, 0)]}, 422, "endpoint_no_go", "source"),
        ({"sources": [centre(0, 5), centre(8, 0)]}, 422, "endpoint_no_go", "source 1"),
        ({"sources": [[0.0, 0.0]]}, 422, "point_outside_raster", "source"),
        ({"sources": []}, 422, "validation_error", "sources"),
        ({"sources": [centre(0, 5)], "max_cost_m": -1}, 422, "validation_error", "max_cost_m"),
        ({"sources": [centre(0, 5)], "output": "slope"}, 422, "validation_error", "output"),
    ],
)
def test_cost_distance_errors(api, body, status, code, needle):
    resp = api.post("/rasters/corridor/cost-distance", json=body)
    assert resp.status_code == status, resp.text
    assert resp.json()["code"] == code and needle in resp.json()["detail"]


def test_window_limit_is_413_with_its_own_code(folder):
    with Server(Settings(rasters=folder, cost_distance_max_cells=50, warm_kernels=False)) as s:
        resp = httpx.post(
            f"{s.url}/rasters/corridor/cost-distance", json={"sources": [centre(0, 5)]}
        )
        assert resp.status_code == 413 and resp.json()["code"] == "cost_distance_too_large"
        assert "120 cells" in resp.json()["detail"]
        small = httpx.post(
            f"{s.url}/rasters/corridor/cost-distance",
            json={"sources": [centre(0, 5)], "max_cost_m": 5.0},
        )
        assert small.status_code == 200  # a budget bounds the window


# -- isochrones -------------------------------------------------------------------------


def to_lonlat(xy):
    lon, lat = warp("EPSG:3006", "EPSG:4326", [p[0] for p in xy], [p[1] for p in xy])
    return list(zip(lon, lat))


def test_isochrone_polygons_hold_exactly_the_reachable_cells(api, folder):
    body = {"point": centre(0, 5), "max_speed_mps": 2.0, "times_s": [40, 10]}
    resp = api.post("/rasters/corridor/isochrone", json=body)
    assert resp.status_code == 200, resp.text
    answer = resp.json()
    assert answer["type"] == "FeatureCollection" and answer["origin_cell"]["row"] == 5
    expected = expected_costs(folder, "corridor", [(5, 0)])
    rows, cols = np.indices(expected.shape)
    points = shapely.points(to_lonlat([centre(c, r) for r, c in zip(rows.ravel(), cols.ravel())]))
    assert [f["properties"]["time_s"] for f in answer["features"]] == [10.0, 40.0]
    for feature in answer["features"]:
        t = feature["properties"]["time_s"]
        inside = (expected <= t * 2.0).ravel()
        assert feature["properties"]["cells"] == inside.sum()
        assert feature["properties"]["area_m2"] == pytest.approx(inside.sum() * 100.0)
        polygon = shapely.geometry.shape(feature["geometry"])
        assert (shapely.contains(polygon, points) == inside).all()


def test_isochrone_in_map_coordinates_holds_the_same_cells(api, folder):
    body = {"point": centre(0, 5), "max_speed_mps": 2.0, "times_s": [40], "coordinates": "map"}
    answer = api.post("/rasters/corridor/isochrone", json=body).json()
    assert answer["coordinates"] == "map"
    feature = answer["features"][0]
    expected = expected_costs(folder, "corridor", [(5, 0)])
    rows, cols = np.indices(expected.shape)
    points = shapely.points([centre(c, r) for r, c in zip(rows.ravel(), cols.ravel())])
    polygon = shapely.geometry.shape(feature["geometry"])
    inside = (expected <= 80.0).ravel()
    assert (shapely.contains(polygon, points) == inside).all()
    assert polygon.area == pytest.approx(feature["properties"]["area_m2"])
    lonlat = api.post("/rasters/corridor/isochrone", json={**body, "coordinates": "lonlat"})
    assert lonlat.json()["features"][0]["properties"] == feature["properties"]


def test_isochrone_follows_the_corridor(api):
    body = {"point": centre(0, 5), "max_speed_mps": 1.0, "times_s": [60]}
    feature = api.post("/rasters/corridor/isochrone", json=body).json()["features"][0]
    polygon = shapely.geometry.shape(feature["geometry"])
    along, across = to_lonlat([centre(5, 5), centre(0, 0)])
    assert polygon.contains(shapely.Point(along))  # 50 m along the cheap row
    assert not polygon.contains(shapely.Point(across))  # 50 m into the dear field


def test_isochrone_geotiff_is_travel_time(api, folder):
    body = {"point": centre(0, 5), "max_speed_mps": 2.0, "times_s": [30], "format": "geotiff"}
    band, profile, tags = tiff(api.post("/rasters/corridor/isochrone", json=body))
    assert tags["units"] == "seconds"
    cols = band.shape[1]
    expected = expected_costs(folder, "corridor", [(5, 0)])[:, :cols] / 2.0
    keep = expected <= 30
    assert ((band != -1) == keep).all()
    np.testing.assert_allclose(band[keep], expected[keep], rtol=1e-6)


def test_generalize_simplifies(api):
    body = {"point": centre(0, 5), "max_speed_mps": 1.0, "times_s": [200]}
    exact = api.post("/rasters/corridor/isochrone", json=body).json()["features"][0]
    simple = api.post("/rasters/corridor/isochrone", json={**body, "generalize_m": 15}).json()[
        "features"
    ][0]
    count = shapely.get_num_coordinates
    assert count(shapely.geometry.shape(simple["geometry"])) < count(
        shapely.geometry.shape(exact["geometry"])
    )
    assert simple["properties"] == exact["properties"]


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"times_s": []}, "times_s"),
        ({"times_s": [0]}, "times_s"),
        ({"generalize_m": -1}, "generalize_m"),
        ({"max_speed_mps": 0}, "max_speed_mps"),
        ({"format": "kml"}, "format"),
        ({"coordinates": "utm"}, "coordinates"),
    ],
)
def test_isochrone_validation(api, change, needle):
    body = {"point": centre(0, 5), "max_speed_mps": 1.0, "times_s": [60], **change}
    resp = api.post("/rasters/corridor/isochrone", json=body)
    assert resp.status_code == 422 and resp.json()["code"] == "validation_error"
    assert needle in resp.json()["detail"]


def test_uniform_isochrone_is_the_octile_octagon(tmp_path):
    size, radius = 61, 25.0
    raster = load_raster(
        write_raster(tmp_path / "flat.tif", np.zeros((size, size), dtype=np.uint8), res=(1.0, 1.0))
    )
    answer = reach.isochrone(raster, [X0 + 30.5, Y0 - 30.5], max_speed_mps=1.0, times_s=[radius])
    cells = answer["features"][0]["properties"]["cells"]
    expected = np.array(reference_cost_distance(raster.slowness, [(30, 30)]))
    assert cells == int((expected <= radius).sum())
    # the 8-connected ball {octile distance <= R} is an octagon of area 2 sqrt(2) R^2
    assert cells == pytest.approx(2 * math.sqrt(2) * radius**2, rel=0.06)


@st.composite
def masks(draw):
    rows, cols = draw(st.integers(1, 9)), draw(st.integers(1, 9))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    mask = rng.random((rows, cols)) < draw(st.sampled_from([0.3, 0.6, 0.9]))
    mask[rng.integers(rows), rng.integers(cols)] = True
    return mask


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(masks(), st.sampled_from([(1.0, 1.0), (10.0, 20.0)]))
def test_polygon_covers_exactly_the_masked_cells(mask, res):
    transform = rasterio.Affine(res[0], 0, 100.0, 0, -res[1], 500.0)
    polygon = reachable_polygon(mask, transform)
    rows, cols = np.indices(mask.shape)
    xs, ys = rasterio.transform.xy(transform, rows.ravel(), cols.ravel())
    inside = shapely.contains(polygon, shapely.points(np.column_stack((xs, ys))))
    assert (inside == mask.ravel()).all()
    assert polygon.area == pytest.approx(mask.sum() * res[0] * res[1])


# -- rasters read window by window ------------------------------------------------------


def test_lazy_raster_gives_the_in_memory_answer(tmp_path):
    from service.raster.files import open_raster
    from tests.raster.test_lazy import terrain, write_tiled

    path = write_tiled(tmp_path / "big.tif", terrain(3))
    lazy, memory = open_raster(path, lazy_min_cells=100), load_raster(path)
    assert lazy.storage == "lazy"
    rows, cols = np.nonzero(~memory.no_go)
    source = [X0 + (cols[0] + 0.5) * 10.0, Y0 - (rows[0] + 0.5) * 10.0]
    for max_cost in (None, 150.0):
        a, b = (reach.cost_distance_tiff(r, [source], max_cost_m=max_cost) for r in (lazy, memory))
        with MemoryFile(a) as fa, fa.open() as sa, MemoryFile(b) as fb, fb.open() as sb:
            assert sa.transform == sb.transform and sa.shape == sb.shape
            np.testing.assert_array_equal(sa.read(1), sb.read(1))
    answers = [reach.isochrone(r, source, max_speed_mps=1.0, times_s=[120]) for r in (lazy, memory)]
    assert answers[0]["features"] == answers[1]["features"]
