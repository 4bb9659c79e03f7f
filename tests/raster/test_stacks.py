"""Layer stacks + profiles composed at start-up, served by a real uvicorn."""

from __future__ import annotations

import shutil
from pathlib import Path

import httpx
import numpy as np
import pytest
import rasterio

from service.build import THESIS, build_layer_stack, compose, read_stack
from service.config import Settings
from service.errors import RasterLoadError
from service.raster.registry import LoadOptions, Registry
from tests.builder.build_helpers import (
    NORTH,
    RES,
    WEST,
    box,
    row_line,
    write_geojson,
    write_plane_dem,
)
from tests.conftest import REPO, Server, write_raster

SLOW = 'description = "slow walker"\n[slope]\ngain = 3.0\n[areas]\nwetland = 20\n'
CAREFUL = 'combine = "multiplicative"\n[areas]\n"*" = "no_go"\n'


def make_folder(root: Path) -> Path:
    """A raster folder: one plain raster, one stack ``area.layers``, two profiles."""
    folder = root / "rasters"
    (folder / "profiles").mkdir(parents=True)
    inputs = root / "inputs"
    inputs.mkdir()
    dem = write_plane_dem(inputs / "dem.tif", 0.1, 0.0)
    wetland = write_geojson(inputs / "wetland.geojson", [box(20, 2, 25, 8)])
    road = write_geojson(inputs / "roads.geojson", [row_line(12)], [{"highway": "track"}])
    build_layer_stack(
        folder / "area.layers", dem_path=dem, no_go_paths=(str(wetland),), go_paths=(str(road),)
    )
    (folder / "profiles" / "slow.toml").write_text(SLOW)
    (folder / "profiles" / "careful.toml").write_text(CAREFUL)
    (folder / "profiles" / "README.md").write_text("not a profile: ignored")
    write_raster(folder / "plain.tif", np.full((4, 4), 10, np.uint8))
    return folder


def test_registry_composes_each_stack_with_each_profile(tmp_path):
    folder = make_folder(tmp_path)
    registry = Registry.from_folder(folder)
    assert registry.names() == ["area-careful", "area-slow", "plain"]
    slow = registry.get("area-slow")
    assert slow.source == "area.layers + profiles/slow.toml"
    assert slow.values[12].tolist() == [0] * 30  # the road
    assert slow.values[5, 22] == round(3 * np.degrees(np.arctan(0.1)) + 20)  # 17 + 20 on wetland
    assert registry.get("area-careful").no_go[5, 22]
    layers = read_stack(folder / "area.layers")
    assert np.array_equal(slow.values, compose(layers, layers_profile(folder, "slow")).cost)
    assert list((folder / "area.layers").iterdir())  # nothing composed is written to disk
    assert sorted(p.name for p in folder.iterdir()) == ["area.layers", "plain.tif", "profiles"]


def layers_profile(folder: Path, name: str):
    from service.build import load_profile

    return load_profile(folder / "profiles" / f"{name}.toml")


def test_service_lists_and_serves_composed_rasters(tmp_path):
    folder = make_folder(tmp_path)
    with Server(Settings(rasters=folder, warm_kernels=False)) as server:
        with httpx.Client(base_url=server.url, timeout=30) as client:
            listed = client.get("/rasters")
            assert listed.status_code == 200
            assert [r["name"] for r in listed.json()] == ["area-careful", "area-slow", "plain"]
            info = client.get("/rasters/area-slow").json()
            assert info["crs"] == "EPSG:3006" and info["shape"] == [20, 30]
            assert info["bounds"] == [WEST, NORTH - 20 * RES, WEST + 30 * RES, NORTH]
            y = NORTH - 12.5 * RES
            route = client.post(
                "/rasters/area-slow/route",
                json={"start": [WEST + 0.5 * RES, y], "destination": [WEST + 29.5 * RES, y]},
            )
            assert route.status_code == 200
            assert route.json()["cost_m"] == pytest.approx(29 * RES)  # along the road, r = 0
            missing = client.get("/rasters/area")
            assert missing.status_code == 404 and missing.json()["code"] == "raster_not_found"


def test_profiles_folder_can_be_given(tmp_path):
    folder = make_folder(tmp_path)
    elsewhere = tmp_path / "unit-classes"
    shutil.move(folder / "profiles", elsewhere)
    (elsewhere / "careful.toml").unlink()
    assert Registry.from_folder(folder, LoadOptions(profiles=elsewhere)).names() == [
        "area-slow",
        "plain",
    ]
    with pytest.raises(RasterLoadError, match="profiles folder .* does not exist"):
        Registry.from_folder(folder)


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        ("bad_profile", "profile .*slow.toml: unknown keys"),
        ("clash", "area-slow.tif and the stack-composed raster area-slow"),
        ("no_manifest", "cannot read manifest.json"),
        ("bad_layer", "features.tif: cannot be read"),
        ("bad_name", "'Area' is not a valid raster name"),
    ],
)
def test_bad_stacks_stop_the_load_naming_the_file(tmp_path, damage, message):
    folder = make_folder(tmp_path)
    stack = folder / "area.layers"
    if damage == "bad_profile":
        (folder / "profiles" / "slow.toml").write_text("speed = 3\n")
    elif damage == "clash":
        write_raster(folder / "area-slow.tif", np.zeros((2, 2), np.uint8))
    elif damage == "no_manifest":
        (stack / "manifest.json").unlink()
    elif damage == "bad_layer":
        (stack / "features.tif").write_bytes(b"garbage")
    else:
        stack.rename(folder / "Area.layers")
    with pytest.raises(RasterLoadError, match=message):
        Registry.from_folder(folder)


def test_shipped_folder_composes_goteborg_and_helsinki_per_profile():
    registry = Registry.from_folder(REPO / "rasters")
    names = registry.names()
    for area in ("goteborg", "helsinki"):
        assert area in names
        assert {f"{area}-{p}" for p in ("infantry", "wheeled", "tracked")} <= set(names)
    # The stack keeps float32 heights: the thesis recipe on it matches goteborg.tif but for
    # a cell whose slope rounds the other way.
    stack = read_stack(REPO / "rasters" / "goteborg.layers")
    with rasterio.open(REPO / "rasters" / "goteborg.tif") as src:
        differ = compose(stack, THESIS).cost != src.read(1)
    assert differ.sum() <= 2
    assert stack.elevation is not None and stack.sea_level_m == 0.0


def test_info_prints_a_stack_per_profile(tmp_path, capsys):
    from service.cli import main

    folder = make_folder(tmp_path)
    assert main(["info", str(folder / "area.layers")]) == 0
    import json

    printed = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in printed] == ["area-careful", "area-slow"]
    (folder / "profiles" / "slow.toml").write_text("combine = 3\n")
    assert main(["info", str(folder)]) == 2
    assert "slow.toml" in capsys.readouterr().err
