"""``costrasterkit build``: profiles, layer stacks, bad input, and the shipped Helsinki data."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
import rasterio

from service.build import add_build_arguments, read_stack, run_build
from tests.builder.build_helpers import box, row_line, write_geojson, write_plane_dem

REPO = Path(__file__).resolve().parents[2]
PROFILES = REPO / "rasters" / "profiles"
ZIP = "/vsizip/rasters/source/helsinki-osm.zip"
HELSINKI_ARGS = [
    "--go",
    f"{ZIP}/roads.geojson",
    "--no-go",
    f"{ZIP}/buildings.geojson",
    f"{ZIP}/water.geojson",
    f"{ZIP}/wetland.geojson",
    "--vegetation",
    f"{ZIP}/vegetation.geojson",
    "--crs",
    "EPSG:3067",
    "--resolution",
    "2",
]  # fmt: skip  (the commands in rasters/README.md)


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="costrasterkit build")
    add_build_arguments(parser)
    return run_build(parser.parse_args(argv))


@pytest.fixture
def inputs(tmp_path) -> dict[str, str]:
    """A sloping DEM (slope 11.3 deg), buildings, a road and a forest raster: one folder."""
    folder = tmp_path / "in"
    folder.mkdir()
    dem = write_plane_dem(folder / "dem.tif", 0.2, 0.0)
    forest = folder / "forest.tif"
    with rasterio.open(dem) as src:
        with rasterio.open(forest, "w", **(src.profile | {"dtype": "uint8", "nodata": None})) as f:
            f.write(np.full((src.height, src.width), 60, np.uint8), 1)
    buildings = write_geojson(folder / "buildings.geojson", [box(2, 2, 5, 5)])
    roads = write_geojson(folder / "roads.geojson", [row_line(10)], [{"highway": "footway"}])
    return {
        "dem": str(dem),
        "forest": str(forest),
        "buildings": str(buildings),
        "roads": str(roads),
        "folder": str(folder),
    }


def test_thesis_recipe_from_all_layers(tmp_path, inputs, capsys):
    out = tmp_path / "cost.tif"
    assert (
        run(
            [
                "--dem",
                inputs["dem"],
                "--forest",
                inputs["forest"],
                "--forest-units",
                "percent",
                "--no-go",
                inputs["buildings"],
                "--go",
                inputs["roads"],
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    with rasterio.open(out) as src:
        cost, tags = src.read(1), src.tags()
    assert cost[3, 3] == 90 and (cost[10] == 0).all()
    assert cost[15, 15] == round(11.3099 + 30 * 0.6)  # 29
    assert tags["COSTRASTERKIT_RECIPE"] == (
        "slope_deg(horn) + 30*forest_density clip 0..89 rounded; height<=0 m or nodata -> 90; "
        "areas buildings -> 90; roads -> 0 (crossing water,wetland,sea)"
    )
    assert tags["COSTRASTERKIT_SOURCES"] == "dem.tif,forest.tif,buildings.geojson,roads.geojson"
    assert "COSTRASTERKIT_PROFILE" not in tags
    line = capsys.readouterr().out
    assert line.startswith(f"wrote {out}: 20 x 30 cells of 10 m, EPSG:3006") and "roads" in line


def test_one_raster_per_profile(tmp_path, inputs, capsys):
    args = [
        "--dem",
        inputs["dem"],
        "--no-go",
        inputs["buildings"],
        "--go",
        inputs["roads"],
        "--out",
        str(tmp_path / "area-{profile}.tif"),
    ]
    for name in ("infantry", "wheeled", "tracked"):
        args += ["--profile", str(PROFILES / f"{name}.toml")]
    assert run(args) == 0
    costs = {}
    for name in ("infantry", "wheeled", "tracked"):
        with rasterio.open(tmp_path / f"area-{name}.tif") as src:
            costs[name] = src.read(1)
            assert src.tags()["COSTRASTERKIT_PROFILE"] == name
    assert costs["infantry"][15, 15] == round(6 + 3 * np.exp(0.0833 * 11.3099))  # 13
    assert costs["wheeled"][15, 15] == round((1 - 0.25) * 90)  # step 10..15 deg: 0.25
    assert costs["tracked"][15, 15] == round((1 - 0.8 * np.exp(-0.05 * 11.3099)) * 90)
    assert costs["wheeled"][10, 15] == round((1 - 0.4) * 90)  # footway coefficient
    assert costs["tracked"][10, 15] == costs["tracked"][15, 15]  # footway: terrain for tanks
    assert capsys.readouterr().out.count("wrote ") == 3


def test_layer_stack_round_trip(tmp_path, inputs):
    out = tmp_path / "area.layers"
    args = [
        "--dem",
        inputs["dem"],
        "--forest",
        inputs["forest"],
        "--forest-units",
        "percent",
        "--no-go",
        inputs["buildings"],
        "--go",
        inputs["roads"],
    ]
    assert run([*args, "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "elevation.tif", "features.tif", "forest.tif", "manifest.json"]  # fmt: skip
    manifest = json.loads((out / "manifest.json").read_text())
    assert [(c["kind"], c["name"], c["bit"]) for c in manifest["feature_classes"]] == [
        ("area", "buildings", 0), ("road", "footway", 1)]  # fmt: skip
    layers = read_stack(out)
    assert layers.grid.shape == (20, 30) and layers.sea_level_m == 0.0
    assert (layers.forest_pct == 60).all()
    direct = tmp_path / "direct.tif"
    assert run([*args, "--out", str(direct)]) == 0
    from service.build import THESIS, compose

    with rasterio.open(direct) as src:
        assert np.array_equal(compose(layers, THESIS).cost, src.read(1))
    assert run([*args, "--out", str(out)]) == 0  # a stack is replaced by a new one
    assert sorted(p.name for p in tmp_path.iterdir()) == ["area.layers", "direct.tif", "in"]


def bad_cases(inputs: dict[str, str], tmp: Path) -> dict[str, tuple[list[str], str]]:
    text = tmp / "in" / "notes.txt"
    text.write_text("not a raster")
    far = write_geojson(tmp / "in" / "far.geojson", [box(5000, 5000, 5001, 5001)])
    geographic = write_plane_dem(tmp / "in" / "geo.tif", crs="EPSG:4326")
    dem = ["--dem", inputs["dem"]]
    profiles = [
        "--profile",
        str(PROFILES / "infantry.toml"),
        "--profile",
        str(PROFILES / "wheeled.toml"),
    ]
    return {
        "missing file": (["--dem", str(tmp / "in" / "nope.tif")], "DEM file not found: "),
        "missing vectors": (
            [*dem, "--no-go", str(tmp / "in" / "nope.gpkg")],
            "--no-go file not found",
        ),
        "unreadable raster": ([*dem, "--forest", str(text)], "cannot read forest raster"),
        "unreadable vectors": ([*dem, "--go", str(text)], "cannot read --go"),
        "vectors off the grid": ([*dem, "--no-go", str(far)], "none of its 1 features lies"),
        "geographic grid": ([*dem, "--crs", "EPSG:4326"], "is geographic"),
        "geographic DEM": (["--dem", str(geographic)], "not a projected CRS in metres"),
        "no CRS for vectors": (["--no-go", inputs["buildings"]], "pass a projected CRS"),
        "no resolution": (
            ["--no-go", inputs["buildings"], "--crs", "EPSG:3006"],
            "pass --resolution",
        ),
        "nothing": ([], "nothing to build from"),
        "sea level without DEM": (
            [
                "--no-go",
                inputs["buildings"],
                "--crs",
                "EPSG:3006",
                "--resolution",
                "10",
                "--sea-level",
                "1",
            ],
            "--sea-level needs",
        ),
        "forest and vegetation": (
            [*dem, "--forest", inputs["forest"], "--vegetation", inputs["buildings"]],
            "--forest and --vegetation",
        ),
        "forest units": ([*dem, "--forest", inputs["forest"]], "pass --forest-units percent"),
        "profiles without {profile}": ([*dem, *profiles], "need an --out holding {profile}"),
        "max cost with profile": ([*dem, "--max-cost", "50", *profiles[:2]], "--max-cost 50"),
        "bad profile": ([*dem, "--profile", str(text)], "unknown format '.txt'"),
    }


CASES = [
    "missing file",
    "missing vectors",
    "unreadable raster",
    "unreadable vectors",
    "vectors off the grid",
    "geographic grid",
    "geographic DEM",
    "no CRS for vectors",
    "no resolution",
    "nothing",
    "sea level without DEM",
    "forest and vegetation",
    "forest units",
    "profiles without {profile}",
    "max cost with profile",
    "bad profile",
]


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_one_line_exit_2_and_no_output(tmp_path, inputs, capsys, case):
    argv, message = bad_cases(inputs, tmp_path)[case]
    before = sorted(p.name for p in Path(inputs["folder"]).iterdir())
    out = tmp_path / "out" / "cost.tif"
    out.parent.mkdir()
    assert run([*argv, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("costrasterkit build: error: ")
    assert captured.err.count("\n") == 1 and message in captured.err
    assert list(out.parent.iterdir()) == []
    assert sorted(p.name for p in Path(inputs["folder"]).iterdir()) == before


def test_stack_with_profile_is_refused_and_a_foreign_folder_kept(tmp_path, inputs, capsys):
    stack = tmp_path / "area.layers"
    argv = ["--dem", inputs["dem"], "--out", str(stack)]
    assert run([*argv, "--profile", str(PROFILES / "infantry.toml")]) == 2
    assert "writes a layer stack" in capsys.readouterr().err
    stack.mkdir()
    (stack / "precious.txt").write_text("keep me")
    assert run(argv) == 2
    assert "is not a layer stack" in capsys.readouterr().err
    assert [p.name for p in stack.iterdir()] == ["precious.txt"]


# --- the shipped Helsinki data ------------------------------------------------------------------


def test_helsinki_build_rebuilds_the_shipped_raster_with_sensible_shares(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(REPO)
    out = tmp_path / "helsinki.tif"
    assert run([*HELSINKI_ARGS, "--out", str(out)]) == 0
    assert "12 features without a usable geometry" in capsys.readouterr().err
    with rasterio.open(out) as built, rasterio.open(REPO / "rasters" / "helsinki.tif") as shipped:
        assert built.profile == shipped.profile and built.tags() == shipped.tags()
        cost = built.read(1)
        assert np.array_equal(cost, shipped.read(1))
        assert built.crs.to_epsg() == 3067 and built.res == (2.0, 2.0)
    shares = {v: float((cost == v).mean()) for v in np.unique(cost)}
    assert 0.20 < shares[90] < 0.40  # buildings, water, wetland in a city centre
    assert shares[0] > 0.5  # roads and open, flat ground (no DEM): the thesis' GO


def test_helsinki_stack_rebuilds_and_profiles_differ(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    out = tmp_path / "helsinki.layers"
    assert run([*HELSINKI_ARGS, "--out", str(out)]) == 0
    built, shipped = read_stack(out), read_stack(REPO / "rasters" / "helsinki.layers")
    assert built.classes == shipped.classes
    assert np.array_equal(built.features, shipped.features)
    assert np.array_equal(built.forest_pct, shipped.forest_pct)
    names = {c.name for c in built.classes}
    assert {"buildings", "water", "wetland", "footway", "primary", "steps"} <= names
    roads = np.zeros(built.grid.shape, bool)
    for c in built.of_kind("road"):
        roads |= built.mask(c)
    buildings = built.mask(next(c for c in built.classes if c.name == "buildings"))
    assert 0.10 < roads.mean() < 0.30 and 0.20 < buildings.mean() < 0.40
    assert 0.01 < (built.forest_pct > 0).mean() < 0.2
    from service.build import compose, load_profile

    shares = {}
    for name in ("infantry", "wheeled", "tracked"):
        result = compose(built, load_profile(PROFILES / f"{name}.toml"))
        shares[name] = (result.share_no_go, result.share_road, float(result.cost.mean()))
    assert all(0.2 < no_go < 0.4 for no_go, _, _ in shares.values())
    assert shares["tracked"][1] < shares["infantry"][1]  # footways do not count for tanks
    assert shares["infantry"][2] < shares["tracked"][2] < shares["wheeled"][2]


def test_progress_bars_only_when_enabled(capsys):
    from service.build.progress import Progress

    for enabled in (True, False):
        with Progress(enabled).stage("reprojecting DEM", 2) as bar:
            bar.update(2)
        with Progress(enabled).stage("reading vectors", 0):
            pass
    err = capsys.readouterr().err
    assert err.count("reprojecting DEM") >= 1 and "2/2" in err
    assert "reading vectors" not in err  # an empty stage shows no bar
    assert not Progress.for_terminal(quiet=True).enabled
