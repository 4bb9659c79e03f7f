"""The builder keeps the DEM's own grid when none is asked for, and puts an asked-for grid
on the DEM's lattice: generated DEMs whose origin is not a multiple of the pixel size."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rasterio
from affine import Affine

from service.build import build_cost_raster, horn_slope_deg, run_build
from service.build.cli import add_build_arguments
from service.build.pipeline import build_layers

#: An origin that is no multiple of any pixel size used here.
WEST, NORTH = 320_003.7, 6_400_001.3


def write_dem(path, rows, cols, res_x, res_y, west=WEST, north=NORTH, crs="EPSG:3006"):
    """A rough, seeded terrain (so resampling would show) on the given grid."""
    rng = np.random.default_rng(rows * 1000 + cols)
    z = (20 + np.cumsum(rng.normal(0, 1.5, (rows, cols)), axis=1)).astype(np.float32)
    transform = Affine(res_x, 0.0, west, 0.0, -res_y, north)
    profile = {"driver": "GTiff", "width": cols, "height": rows, "count": 1,
               "dtype": "float32", "crs": crs, "transform": transform}  # fmt: skip
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z, 1)
    return z, transform


def parse(argv):
    import argparse

    parser = argparse.ArgumentParser()
    add_build_arguments(parser)
    return parser.parse_args(argv)


@pytest.mark.parametrize(("res_x", "res_y"), [(10.0, 10.0), (10.0, 20.0), (7.5, 4.0)])
def test_no_grid_options_keep_the_dem_grid_exactly(tmp_path, capsys, res_x, res_y):
    dem, out = tmp_path / "dem.tif", tmp_path / "cost.tif"
    z, transform = write_dem(dem, 111, 111, res_x, res_y)
    assert run_build(parse(["--dem", str(dem), "--out", str(out)])) == 0
    with rasterio.open(out) as src:
        assert src.transform == transform and src.shape == (111, 111)
        cost = src.read(1)
    size = f"{res_x:g}" if res_x == res_y else f"{res_x:g} x {res_y:g}"
    assert f"wrote {out}: 111 x 111 cells of {size} m, EPSG:3006" in capsys.readouterr().out
    layers = build_layers(dem_path=dem)
    assert layers.grid.transform == transform
    assert np.array_equal(layers.elevation, z.astype(np.float64))  # read, not resampled
    slope = horn_slope_deg(z.astype(np.float64), res_x, res_y)  # on the DEM's own cells
    land = z > 0
    want = np.where(land, np.clip(np.rint(slope), 0, 89), 90)
    assert np.array_equal(cost, want.astype(np.uint8))


def test_an_asked_resolution_lies_on_the_dem_lattice(tmp_path):
    dem, out = tmp_path / "dem.tif", tmp_path / "cost.tif"
    write_dem(dem, 111, 111, 10.0, 10.0)
    report = build_cost_raster(out, dem_path=dem, resolution_m=20.0)
    with rasterio.open(out) as src:
        t = src.transform
        assert (t.a, t.e) == (20.0, -20.0)
        assert t.c == pytest.approx(WEST) and t.f == pytest.approx(NORTH)  # the DEM's corner
        assert src.shape == (56, 56)  # 1110 m covered by whole 20 m cells
    assert report.bounds[0] == pytest.approx(WEST)


def test_asked_bounds_are_snapped_outward_onto_the_dem_lattice(tmp_path):
    dem, out = tmp_path / "dem.tif", tmp_path / "cost.tif"
    write_dem(dem, 111, 111, 10.0, 10.0)
    bounds = (WEST + 104.0, NORTH - 596.0, WEST + 391.0, NORTH - 203.0)
    build_cost_raster(out, dem_path=dem, resolution_m=10.0, bounds=bounds)
    with rasterio.open(out) as src:
        left, bottom, right, top = src.bounds
        for edge, origin in ((left, WEST), (right, WEST), (bottom, NORTH), (top, NORTH)):
            cells = (edge - origin) / 10.0
            assert math.isclose(cells, round(cells), abs_tol=1e-6), (edge, origin)
        assert (left, right) == (pytest.approx(WEST + 100), pytest.approx(WEST + 400))
        assert (bottom, top) == (pytest.approx(NORTH - 600), pytest.approx(NORTH - 200))
        assert src.shape == (40, 30)


def test_a_dem_in_another_crs_still_gets_whole_multiples(tmp_path):
    """No lattice of the DEM exists in another CRS: edges on multiples of the cell size."""
    dem, out = tmp_path / "dem.tif", tmp_path / "cost.tif"
    write_dem(dem, 60, 60, 0.0005, 0.0005, west=11.9, north=57.7, crs="EPSG:4326")
    build_cost_raster(out, dem_path=dem, crs="EPSG:3006", resolution_m=25.0)
    with rasterio.open(out) as src:
        t = src.transform
        assert t.c % 25.0 == 0.0 and t.f % 25.0 == 0.0
