"""The simulator benchmark runs end to end on a tiny raster (figures not checked)."""

from __future__ import annotations

import json
import shutil

import numpy as np
from conftest import write_raster

from bench import bench_simulator


def test_simulator_bench_runs_on_a_tiny_raster(tmp_path, capsys):
    folder = tmp_path / "rasters"
    folder.mkdir()
    values = np.full((40, 40), 20, dtype=np.uint8)
    values[10:30, 18:22] = 90  # a lake to walk round
    write_raster(folder / "tiny.tif", values)
    out = tmp_path / "figures.json"
    argv = ["--rasters", str(folder), "--grid", "tiny.tif", "--units", "3", "--max-km", "0.3"]
    argv += ["--classes", "tiny:1.5,tiny:4,tiny:8", "--out", str(out)]
    if shutil.which("python2.7"):
        argv += ["--client", "--client-units", "2"]
    assert bench_simulator.main(argv) == 0
    figures = json.loads(out.read_text())
    for mode in ("single", "batch") + (("client27",) if "--client" in argv else ()):
        assert figures[mode]["units"] == figures[mode]["arrived"] + figures[mode]["stuck_units"]
        assert figures[mode]["steps"] > 0
    assert "arrival / travel_time_s" in capsys.readouterr().out


def test_simulator_bench_steps_with_slope_distance(tmp_path, capsys):
    folder = tmp_path / "rasters"
    folder.mkdir()
    values = np.full((30, 30), 20, dtype=np.uint8)
    values[8:22, 14:17] = 90
    write_raster(folder / "hill.tif", values)
    rows, cols = np.mgrid[0:30, 0:30]
    heights = (40.0 * np.sin(rows / 5.0) * np.cos(cols / 7.0)).astype(np.float32)
    heights[3, 3] = np.nan  # an unknown height counts as level
    write_raster(folder / "hill.elevation.tif", heights)
    out = tmp_path / "figures.json"
    argv = ["--rasters", str(folder), "--grid", "hill.tif", "--units", "3", "--max-km", "0.2"]
    argv += ["--classes", "hill:1.5,hill:4,hill:8", "--slope-distance", "--out", str(out)]
    assert bench_simulator.main(argv) == 0
    figures = json.loads(out.read_text())
    for mode in ("single", "batch"):
        assert figures[mode]["steps"] > 0
        assert 0 <= figures[mode]["off_steps_3d"] <= figures[mode]["steps"]
    printed = capsys.readouterr().out
    assert "slope_distance" in printed and "against the 3-D displacement" in printed


def test_heights_are_bilinear_between_centres_and_clamped(tmp_path):
    from service.raster.files import load_raster, with_elevation

    write_raster(tmp_path / "g.tif", np.full((3, 4), 20, dtype=np.uint8))
    z = np.arange(12, dtype=np.float32).reshape(3, 4) * 10.0  # 10 per column, 40 per row
    write_raster(tmp_path / "g.elevation.tif", z)
    raster = with_elevation(load_raster(tmp_path / "g.tif"), tmp_path / "g.tif")
    heights = bench_simulator.Heights(raster)
    x, y = raster.cell_centre(1, 2)
    assert heights.at(x, y) == 60.0
    x, y = raster.cell_centre(1.25, 2.5)  # a quarter row down, half a column right
    assert abs(heights.at(x, y) - (60.0 + 10.0 + 5.0)) < 1e-9
    x, y = raster.cell_centre(-0.4, 3.4)  # outside the centre lattice: the corner centre
    assert heights.at(x, y) == 30.0


def test_slope_model_check_runs_and_finds_the_worked_example(tmp_path, capsys):
    from bench import check_slope_model

    write_raster(tmp_path / "g.tif", np.full((6, 6), 20, dtype=np.uint8))
    rows, cols = np.mgrid[0:6, 0:6]
    write_raster(tmp_path / "g.elevation.tif", (3.0 * rows * cols).astype(np.float32))
    argv = ["--raster", str(tmp_path / "g.tif"), "--samples", "200"]
    assert check_slope_model.main(argv) == 0
    printed = capsys.readouterr().out
    assert "re-planned 9.0078 m (+16.04%)" in printed and "grid corners" in printed


def test_slope_route_bench_runs(tmp_path, capsys):
    from bench import bench_slope_routes

    write_raster(tmp_path / "g.tif", np.full((20, 20), 20, dtype=np.uint8))
    rows, cols = np.mgrid[0:20, 0:20]
    write_raster(tmp_path / "g.elevation.tif", (2.0 * rows + cols).astype(np.float32))
    argv = ["--raster", str(tmp_path / "g.tif"), "--routes", "2", "--reach", "5"]
    assert bench_slope_routes.main(argv) == 0
    assert "16 neighbours, slope_distance" in capsys.readouterr().out
