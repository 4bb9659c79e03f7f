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
