"""The benchmarks import and run end to end on a 64 x 64 terrain (figures not checked)."""

from __future__ import annotations

import json

from bench import run


def test_bench_runs_on_a_tiny_terrain(tmp_path, capsys):
    out = tmp_path / "results.json"
    assert run.main(["--smoke", "--out", str(out)]) == 0
    results = json.loads(out.read_text())
    summary = results["terrain"]["random pairs"]["summary"]
    assert summary["pairs"] == 3 and summary["max_relative_difference"] < 1e-9
    assert "ratio (median)" in capsys.readouterr().out
