"""Loading cost rasters, their metadata, and points -> cells."""

from __future__ import annotations

import numpy as np
import pytest
from affine import Affine
from rasterio.warp import transform as warp_transform

from service.errors import InvalidInput, PointOutsideRaster, RasterLoadError
from service.raster.coords import normalise_crs, point_to_cell
from service.raster.files import load_raster
from service.raster.registry import Registry
from tests.conftest import ORIGIN


def test_metadata_and_no_go(make_raster):
    values = np.full((4, 5), 45, dtype=np.uint8)
    values[0, :] = 90
    values[1, 0] = 255  # above max_cost: NO-GO
    raster = load_raster(make_raster("field", values, res=(10.0, 20.0)))
    meta = raster.metadata()
    assert meta["shape"] == [4, 5] and meta["resolution"] == [10.0, 20.0]
    assert meta["bounds"] == [ORIGIN[0], ORIGIN[1] - 80, ORIGIN[0] + 50, ORIGIN[1]]
    assert meta["crs"] == "EPSG:3006" and meta["max_cost"] == 90
    assert meta["no_go_share"] == pytest.approx(6 / 20)
    assert raster.slowness[2, 2] == pytest.approx(2.0)
    assert np.isinf(raster.slowness[1, 0])


def test_nodata_is_no_go_and_tag_sets_max_cost(make_raster):
    values = np.array([[0, 100, 7]], dtype=np.uint16)
    path = make_raster("t", values, nodata=7, tags={"COSTRASTERKIT_MAX_COST": "200"})
    raster = load_raster(path)
    assert raster.max_cost == 200
    assert raster.no_go.tolist() == [[False, False, True]]
    assert raster.slowness[0, 1] == pytest.approx(2.0)


@pytest.mark.parametrize(
    ("name", "kwargs", "reason"),
    [
        ("bands", {"values": np.zeros((2, 3, 3), np.uint8)}, "2 bands"),
        ("nocrs", {"values": np.zeros((3, 3), np.uint8), "crs": None}, "no CRS"),
        (
            "geo",
            {
                "values": np.zeros((3, 3), np.uint8),
                "crs": "EPSG:4326",
                "res": (0.001, 0.001),
                "origin": (11.0, 58.0),
            },
            "geographic",
        ),
        ("floats", {"values": np.zeros((3, 3), np.float32)}, "dtype float32"),
        ("negative", {"values": np.full((3, 3), -1, np.int16)}, "negative"),
        (
            "rotated",
            {"values": np.zeros((3, 3), np.uint8), "transform": Affine(10, 2, 0, 1, -10, 0)},
            "rotated",
        ),
        (
            "badtag",
            {"values": np.zeros((3, 3), np.uint8), "tags": {"COSTRASTERKIT_MAX_COST": "lots"}},
            "not a positive integer",
        ),
    ],
)
def test_bad_rasters_are_refused_by_name(make_raster, name, kwargs, reason):
    path = make_raster(name, **kwargs)
    with pytest.raises(RasterLoadError) as err:
        load_raster(path)
    assert str(path) in err.value.detail and reason in err.value.detail


def test_unreadable_file_and_bad_name(tmp_path):
    garbage = tmp_path / "junk.tif"
    garbage.write_bytes(b"not a tiff at all")
    with pytest.raises(RasterLoadError, match="cannot be read"):
        load_raster(garbage)
    with pytest.raises(RasterLoadError, match="not a valid raster name"):
        load_raster(tmp_path / "Upper Case.tif")


def test_registry_from_folder(make_raster, tmp_path):
    make_raster("b", np.zeros((2, 2), np.uint8))
    make_raster("a", np.zeros((2, 2), np.uint8))
    registry = Registry.from_folder(tmp_path / "rasters")
    assert registry.names() == ["a", "b"]
    with pytest.raises(LookupError, match="no raster named 'c'"):
        registry.get("c")
    with pytest.raises(RasterLoadError, match="does not exist"):
        Registry.from_folder(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RasterLoadError, match="no \\*.tif"):
        Registry.from_folder(tmp_path / "empty")


def test_components_follow_the_squeeze_rule(make_raster):
    values = np.zeros((2, 2), np.uint8)
    values[0, 1] = values[1, 0] = 90
    raster = load_raster(make_raster("sq", values))
    four, eight = raster.components(False), raster.components(True)
    assert four[0, 0] != four[1, 1]
    assert eight[0, 0] == eight[1, 1]


@pytest.fixture
def field(make_raster):
    return load_raster(make_raster("field", np.zeros((4, 5), np.uint8), res=(10.0, 20.0)))


@pytest.mark.parametrize(
    ("point", "cell"),
    [
        ((ORIGIN[0] + 0.0, ORIGIN[1] - 0.0), (0, 0)),
        ((ORIGIN[0] + 15.0, ORIGIN[1] - 25.0), (1, 1)),
        ((ORIGIN[0] + 50.0, ORIGIN[1] - 80.0), (3, 4)),  # the far corner belongs to the raster
        ((ORIGIN[0] + 49.999, ORIGIN[1] - 79.999), (3, 4)),
    ],
)
def test_points_map_to_containing_cell(field, point, cell):
    assert point_to_cell(field, point, None, "start") == cell


def test_pixel_and_lonlat_points(field):
    assert point_to_cell(field, (4, 3), "pixel", "start") == (3, 4)
    assert point_to_cell(field, (2.7, 0.2), "pixel", "start") == (0, 2)
    lon, lat = warp_transform("EPSG:3006", "EPSG:4326", [ORIGIN[0] + 35], [ORIGIN[1] - 45])
    assert point_to_cell(field, (lon[0], lat[0]), "EPSG:4326", "start") == (2, 3)


@pytest.mark.parametrize(
    ("point", "crs"),
    [
        ((ORIGIN[0] - 1, ORIGIN[1]), None),
        ((ORIGIN[0], ORIGIN[1] + 0.5), None),
        ((5, 0), "pixel"),
        ((-0.5, 0), "pixel"),
        ((0.0, 0.0), "EPSG:4326"),
    ],
)
def test_points_outside_are_refused(field, point, crs):
    with pytest.raises(PointOutsideRaster, match="outside raster 'field'"):
        point_to_cell(field, point, crs, "destination")


@pytest.mark.parametrize("value", ["EPSG:99999", "foo", "", "pixels"])
def test_unknown_crs_values(value):
    with pytest.raises(InvalidInput):
        normalise_crs(value)


def test_crs_values_normalise():
    assert normalise_crs(None) is None
    assert normalise_crs("PIXEL") == "pixel"
    assert normalise_crs("epsg:4326") == "EPSG:4326"
