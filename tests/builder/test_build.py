"""service/build.py: Horn slope, the cost-raster recipe, the CLI glue, the default raster."""

from __future__ import annotations

import argparse
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine

from service.build import (
    DEFAULT_DEM,
    BuildError,
    add_build_arguments,
    build_cost_raster,
    horn_slope_deg,
    run_build,
)

REPO = Path(__file__).resolve().parents[2]
DEFAULT_RASTER = REPO / "rasters" / "goteborg.tif"
README_ARGS = [
    "--dem", "rasters/source/N57E011.hgt.zip", "--out", "OUT", "--crs", "EPSG:3006",
    "--resolution", "50", "--sea-level", "0",
]  # fmt: skip


def plane(rows: int, cols: int, res_x: float, res_y: float, a: float, b: float) -> np.ndarray:
    """Heights z = a*x + b*y on a north-up grid (x east, y north, metres)."""
    x = np.arange(cols)[None, :] * res_x
    y = -np.arange(rows)[:, None] * res_y
    return 100.0 + a * x + b * y


def slope_deg(a: float, b: float) -> float:
    return math.degrees(math.atan(math.hypot(a, b)))


# --- horn_slope_deg ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "b", "res_x", "res_y"),
    [(0.3, -0.7, 30.0, 20.0), (-1.2, 0.0, 5.0, 12.5), (0.0, 2.0, 90.0, 25.0), (0.05, 0.05, 1, 3)],
)
def test_horn_slope_of_plane_on_non_square_pixels(a, b, res_x, res_y):
    slope = horn_slope_deg(plane(9, 7, res_x, res_y, a, b), res_x, res_y)
    # Interior: Horn's differences are exact on a plane.
    np.testing.assert_allclose(slope[1:-1, 1:-1], slope_deg(a, b), atol=1e-6, rtol=0)
    # Edges replicate the border, so the gradient *across* an edge is halved; along it, exact.
    np.testing.assert_allclose(slope[1:-1, [0, -1]], slope_deg(a / 2, b), atol=1e-6, rtol=0)
    np.testing.assert_allclose(slope[[0, -1], 1:-1], slope_deg(a, b / 2), atol=1e-6, rtol=0)
    corners = slope[[0, 0, -1, -1], [0, -1, 0, -1]]
    np.testing.assert_allclose(corners, slope_deg(a / 2, b / 2), atol=1e-6, rtol=0)


def test_horn_slope_of_flat_plane_is_zero_everywhere():
    slope = horn_slope_deg(np.full((5, 6), 42.0), 10.0, 20.0)
    assert slope.dtype == np.float64
    assert np.array_equal(slope, np.zeros((5, 6)))


@pytest.mark.parametrize(("res_x", "res_y"), [(10.0, 10.0), (12.0, 8.0)])
def test_horn_slope_of_cone_is_constant_away_from_apex(res_x, res_y):
    n, k = 81, 0.5
    x = np.arange(n)[None, :] * res_x
    y = -np.arange(n)[:, None] * res_y
    r = np.hypot(x - x[0, n // 2], y - y[n // 2, 0])
    slope = horn_slope_deg(100.0 - k * r, res_x, res_y)
    error = np.abs(slope - math.degrees(math.atan(k)))
    interior = np.zeros((n, n), dtype=bool)
    interior[1:-1, 1:-1] = True
    cell = max(res_x, res_y)
    # Horn's error on curved ground falls off like 1/r^2 from the apex.
    assert error[interior & (r >= 10 * cell)].max() < 0.1
    assert error[interior & (r >= 20 * cell)].max() < 0.02
    assert slope[n // 2, n // 2] == 0.0  # symmetric about the apex


def test_horn_slope_nan_spreads_to_the_3x3_window():
    z = plane(7, 7, 10.0, 10.0, 0.1, 0.2)
    z[3, 3] = np.nan
    slope = horn_slope_deg(z, 10.0, 10.0)
    expected_nan = np.zeros((7, 7), dtype=bool)
    expected_nan[2:5, 2:5] = True
    assert np.array_equal(np.isnan(slope), expected_nan)


@pytest.mark.parametrize(
    ("elevation", "res_x", "res_y"),
    [(np.zeros(5), 1.0, 1.0), (np.zeros((0, 3)), 1.0, 1.0), (np.zeros((3, 3)), 0.0, 1.0),
     (np.zeros((3, 3)), 1.0, -5.0), (np.zeros((3, 3)), math.inf, 1.0)],
)  # fmt: skip
def test_horn_slope_rejects_bad_input(elevation, res_x, res_y):
    with pytest.raises(ValueError):
        horn_slope_deg(elevation, res_x, res_y)


# --- build_cost_raster on a synthetic DEM ----------------------------------------------------

RES = 10.0
WEST, NORTH = 320_000.0, 6_400_000.0  # whole multiples of RES: the grid is kept as it is
GRAD_X, GRAD_Y = 0.15, -0.12  # slope 10.97 deg -> cost 11
SEA_COLS, NODATA = 12, -9999.0


def write_dem(path: Path, rows: int = 30, cols: int = 40) -> np.ndarray:
    """A plane rising east in EPSG:3006 with sea (height 0) in the west and a nodata block."""
    z = plane(rows, cols, RES, RES, GRAD_X, GRAD_Y).astype(np.float32)
    z[:, :SEA_COLS] = 0.0
    z[20:25, 30:35] = NODATA
    profile = {"driver": "GTiff", "width": cols, "height": rows, "count": 1, "dtype": "float32",
               "crs": "EPSG:3006", "transform": Affine(RES, 0.0, WEST, 0.0, -RES, NORTH),
               "nodata": NODATA}  # fmt: skip
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z, 1)
    return z


def test_build_cost_raster_recipe_on_synthetic_plane(tmp_path):
    dem = tmp_path / "dem.tif"
    write_dem(dem)
    out = tmp_path / "cost.tif"
    report = build_cost_raster(out, dem_path=dem, crs="EPSG:3006", resolution_m=RES)
    with rasterio.open(out) as src:
        cost = src.read(1)
        assert src.dtypes == ("uint8",)
        assert src.nodata is None
        assert src.crs.to_epsg() == 3006
        assert src.transform == Affine(RES, 0.0, WEST, 0.0, -RES, NORTH)
        assert src.profile["tiled"] and src.profile["compress"] == "deflate"
        tags = src.tags()
    assert tags["COSTRASTERKIT_MAX_COST"] == "90"
    assert tags["COSTRASTERKIT_SOURCES"] == "dem.tif"
    assert "horn" in tags["COSTRASTERKIT_RECIPE"]
    assert cost.shape == (30, 40)
    assert (cost[:, :SEA_COLS] == 90).all()
    assert (cost[19:26, 29:36] == 90).all()  # nodata and the cells whose window touches it
    plain = np.zeros(cost.shape, dtype=bool)  # land whose 3x3 window is all land, off the edges
    plain[1:-1, SEA_COLS + 1 : -1] = True
    plain[19:26, 29:36] = False
    assert (cost[plain] == round(slope_deg(GRAD_X, GRAD_Y))).all()
    coast = cost[:, SEA_COLS]  # land beside the sea: Horn sees a ~120 m cliff, steep but not NO-GO
    assert ((coast > 75) & (coast < 90)).all()
    assert report.shape == (30, 40)
    assert report.crs == "EPSG:3006"
    assert report.bounds == (WEST, NORTH - 30 * RES, WEST + 40 * RES, NORTH)
    assert report.share_no_go == pytest.approx((cost == 90).mean())
    assert report.max_cost == 90


def test_build_clips_slope_below_max_cost(tmp_path):
    dem = tmp_path / "dem.tif"
    write_dem(dem)
    out = tmp_path / "cost.tif"
    build_cost_raster(out, dem_path=dem, resolution_m=RES, max_cost=5)
    with rasterio.open(out) as src:
        cost, tags = src.read(1), src.tags()
    assert set(np.unique(cost)) == {4, 5}  # slope 11 deg clipped to 4; NO-GO is 5
    assert tags["COSTRASTERKIT_MAX_COST"] == "5"


@pytest.mark.parametrize("crs", ["EPSG:4326", "OGC:CRS84", "EPSG:4619"])
def test_geographic_target_crs_is_refused(tmp_path, crs):
    dem = tmp_path / "dem.tif"
    write_dem(dem)
    with pytest.raises(BuildError, match="geographic") as caught:
        build_cost_raster(tmp_path / "cost.tif", dem_path=dem, crs=crs)
    assert caught.value.code == "build_input"
    assert list(tmp_path.iterdir()) == [dem]


@pytest.mark.parametrize(
    ("crs", "message"), [("EPSG:2229", "not metres"), ("no-such-crs", "unknown target CRS")]
)
def test_other_bad_crs_is_refused(tmp_path, crs, message):
    dem = tmp_path / "dem.tif"
    write_dem(dem)
    with pytest.raises(BuildError, match=message):
        build_cost_raster(tmp_path / "cost.tif", dem_path=dem, crs=crs)


@pytest.mark.parametrize("form", ["{p}", "zip://{p}!x.hgt", "{p}.zip"])
def test_missing_dem_is_refused_naming_the_file(tmp_path, form):
    missing = form.format(p=tmp_path / "nowhere.hgt")
    with pytest.raises(BuildError) as caught:
        build_cost_raster(tmp_path / "cost.tif", dem_path=missing)
    assert str(tmp_path / "nowhere.hgt") in str(caught.value)
    assert "--dem" in str(caught.value)
    assert caught.value.code == "build_input"


def test_unreadable_dem_and_zip_without_one_hgt_are_refused(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a raster")
    with pytest.raises(BuildError, match="cannot read DEM"):
        build_cost_raster(tmp_path / "cost.tif", dem_path=text)
    archive = tmp_path / "empty.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        zf.writestr("readme.txt", "no heights here")
    with pytest.raises(BuildError, match="holds 0 .hgt files"):
        build_cost_raster(tmp_path / "cost.tif", dem_path=archive)


@pytest.mark.parametrize(
    "kwargs",
    [{"bounds": (0.0, 0.0, 1000.0, 1000.0)}, {"bounds": (5.0, 5.0, 1.0, 9.0)},
     {"bounds": (0.0, 0.0, 1e9, 1e9)}, {"resolution_m": 0.0}, {"max_cost": 0},
     {"max_cost": 256}, {"sea_level_m": 1000.0}, {"sea_level_m": math.nan}],
)  # fmt: skip
def test_failed_build_keeps_previous_output_and_leaves_no_temp_file(tmp_path, kwargs):
    dem = tmp_path / "dem.tif"
    write_dem(dem)
    out = tmp_path / "cost.tif"
    out.write_bytes(b"previous build")
    with pytest.raises(BuildError):
        build_cost_raster(out, dem_path=dem, **kwargs)
    assert out.read_bytes() == b"previous build"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cost.tif", "dem.tif"]


def test_failure_while_writing_leaves_no_output_and_no_temp_file(tmp_path):
    dem = tmp_path / "dem.tif"
    write_dem(dem)
    out = tmp_path / "cost.tif"
    out.mkdir()  # the raster is written in full, then cannot replace a folder
    with pytest.raises(BuildError, match="cannot write") as caught:
        build_cost_raster(out, dem_path=dem, resolution_m=RES)
    assert caught.value.code == "build_output"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cost.tif", "dem.tif"]
    assert list(out.iterdir()) == []
    with pytest.raises(BuildError, match="cannot write"):
        build_cost_raster(tmp_path / "no-folder" / "cost.tif", dem_path=dem, resolution_m=RES)


# --- CLI glue and the default raster ---------------------------------------------------------


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="costrasterkit build")
    add_build_arguments(parser)
    return parser.parse_args(argv)


def test_cli_defaults():
    args = parse(["--out", "x.tif"])
    assert (args.dem, args.crs, args.resolution, args.sea_level, args.max_cost) == (
        None, None, None, None, None)  # fmt: skip
    assert args.bounds is None and args.profile == [] and not args.quiet
    assert Path(DEFAULT_DEM.removeprefix("zip://").split("!")[0]).is_file()


def test_cli_error_exits_2_with_message(tmp_path, capsys):
    args = parse(["--dem", str(tmp_path / "missing.tif"), "--out", str(tmp_path / "o.tif")])
    assert run_build(args) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("costrasterkit build: error: DEM file not found: ")
    assert str(tmp_path / "missing.tif") in captured.err
    assert captured.out == ""


def test_cli_bounds_crop_the_grid(tmp_path, capsys):
    dem = tmp_path / "dem.tif"
    write_dem(dem)
    out = tmp_path / "crop.tif"
    bounds = ["320100", "6399805", "320200", "6399900"]  # snapped outward to 10 m multiples
    args = parse(["--dem", str(dem), "--out", str(out), "--resolution", "10", "--bounds", *bounds])
    assert run_build(args) == 0
    with rasterio.open(out) as src:
        assert src.bounds == (320100.0, 6399800.0, 320200.0, 6399900.0)
    assert capsys.readouterr().out.startswith(f"wrote {out}: 10 x 10 cells of 10 m, EPSG:3006")


def test_readme_command_rebuilds_the_default_raster_cell_for_cell(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(REPO)  # the README's command uses paths relative to the repository
    out = tmp_path / "goteborg.tif"
    assert run_build(parse([str(out) if a == "OUT" else a for a in README_ARGS])) == 0
    assert "EPSG:3006" in capsys.readouterr().out
    with rasterio.open(out) as built, rasterio.open(DEFAULT_RASTER) as shipped:
        assert built.profile == shipped.profile
        assert built.tags() == shipped.tags()
        assert np.array_equal(built.read(1), shipped.read(1))
