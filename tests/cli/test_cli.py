"""The command line as a real subprocess: ``serve``, ``info`` and ``--version``."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import numpy as np
import pytest
from conftest import REPO, corridor, write_raster

import service

CLI = [sys.executable, "-m", "service.cli"]
START_TIMEOUT_S = 240  # a cold numba cache compiles every kernel first


def env(**extra: str) -> dict[str, str]:
    """The test's environment without any COSTRASTERKIT_* setting, plus ``extra``."""
    clean = {k: v for k, v in os.environ.items() if not k.startswith("COSTRASTERKIT_")}
    return {**clean, **extra}


def run(*args: str, environ: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, timeout=60, env=environ or env(), cwd=REPO
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def good_folder(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    write_raster(folder / "alpha.tif", corridor())
    write_raster(folder / "beta-2.tif", np.full((3, 4), 5, dtype=np.uint8), res=(25.0, 25.0))
    return folder


@contextmanager
def serving(args: list[str], environ: dict, log: Path) -> Iterator[subprocess.Popen]:
    """Start ``costrasterkit serve``; terminate it and wait for it on the way out."""
    with log.open("w") as out:
        proc = subprocess.Popen(
            [*CLI, "serve", *args], stdout=out, stderr=subprocess.STDOUT, env=environ, cwd=REPO
        )
        try:
            yield proc
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)


def wait_healthy(proc: subprocess.Popen, port: int, log: Path) -> dict:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"serve exited with {proc.returncode}:\n{log.read_text()}"
        try:
            resp = httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=2)
        except httpx.TransportError:
            time.sleep(0.1)
            continue
        assert resp.status_code == 200, resp.text
        return resp.json()
    pytest.fail(f"serve did not answer /healthz within {START_TIMEOUT_S} s:\n{log.read_text()}")


@pytest.mark.parametrize("how", ["flags", "env", "flags-over-env"])
def test_serve(tmp_path, how):
    folder = good_folder(tmp_path / "rasters")
    port, other = free_port(), free_port()
    args, environ = {
        "flags": (["--rasters", str(folder), "--port", str(port)], env()),
        "env": ([], env(COSTRASTERKIT_RASTERS=str(folder), COSTRASTERKIT_PORT=str(port))),
        "flags-over-env": (
            ["--rasters", str(folder), "--port", str(port)],
            env(COSTRASTERKIT_RASTERS=str(tmp_path / "nowhere"), COSTRASTERKIT_PORT=str(other)),
        ),
    }[how]
    log = tmp_path / "serve.log"
    with serving(args, environ, log) as proc:
        health = wait_healthy(proc, port, log)
        assert health["status"] == "ok" and health["version"] == service.__version__
        assert health["rasters"] == ["alpha", "beta-2"]
        meta = httpx.get(f"http://127.0.0.1:{port}/rasters/beta-2", timeout=5).json()
        assert (meta["shape"], meta["resolution"], meta["crs"]) == (
            [3, 4],
            [25.0, 25.0],
            "EPSG:3006",
        )
    text = log.read_text()
    # uvicorn shuts down gracefully, then re-raises SIGTERM (newer versions)
    assert proc.returncode in (0, -signal.SIGTERM), text
    assert "Application shutdown complete" in text
    assert "loaded alpha: 12x10 cells, EPSG:3006, 7.5% NO-GO" in text
    assert "Traceback" not in text


def two_bands(d):
    return write_raster(d / "two.tif", np.zeros((2, 3, 3), dtype=np.uint8))


def no_crs(d):
    return write_raster(d / "nocrs.tif", np.zeros((3, 3), dtype=np.uint8), crs=None)


def float32(d):
    return write_raster(d / "flt.tif", np.zeros((3, 3), dtype=np.float32))


def negative(d):
    return write_raster(d / "neg.tif", np.array([[0, -3], [5, 9]], dtype=np.int16))


def garbage(d):
    (d / "x.tif").write_bytes(b"II*\x00 this is not really a GeoTIFF \x00\xff" * 4)
    return d / "x.tif"


def upper_case(d):
    return write_raster(d / "Upper.tif", np.zeros((3, 3), dtype=np.uint8))


BAD = [
    (two_bands, "has 2 bands; a cost raster has exactly one"),
    (no_crs, "has no CRS"),
    (float32, "has dtype float32"),
    (negative, "has negative values (min -3)"),
    (garbage, "cannot be read as a raster"),
    (upper_case, "the file stem 'Upper' is not a valid raster name"),
]


@pytest.mark.parametrize("make, reason", BAD, ids=[make.__name__ for make, _ in BAD])
def test_serve_refuses_a_bad_raster(tmp_path, make, reason):
    folder = good_folder(tmp_path / "rasters")  # good files beside it do not save it
    bad = make(folder)
    started = time.monotonic()
    result = run("serve", "--rasters", str(folder), "--port", str(free_port()))
    assert time.monotonic() - started < 30
    assert result.returncode == 2, result.stderr
    error = result.stderr.strip().splitlines()[-1]
    assert error.startswith("costrasterkit serve: error: raster file ")
    assert str(bad) in error and reason in error
    assert "Traceback" not in result.stderr and "Uvicorn running" not in result.stderr


@pytest.mark.parametrize(
    "name, setup, reason",
    [
        ("missing", lambda p: None, "does not exist"),
        ("empty", lambda p: p.mkdir(), "holds no *.tif file"),
    ],
    ids=["missing", "empty"],
)
def test_serve_refuses_a_bad_folder(tmp_path, name, setup, reason):
    folder = tmp_path / name
    setup(folder)
    result = run("serve", "--rasters", str(folder), "--port", str(free_port()))
    assert result.returncode == 2, result.stderr
    assert f"costrasterkit serve: error: raster folder {str(folder)!r} {reason}" in result.stderr
    assert "Traceback" not in result.stderr


def test_info_file(tmp_path):
    path = good_folder(tmp_path / "rasters") / "alpha.tif"
    result = run("info", str(path))
    assert result.returncode == 0, result.stderr
    (meta,) = json.loads(result.stdout)
    assert meta["preprocessing"]["state"] in ("off", "pending", "ready")  # routing state
    assert {
        k: meta[k]
        for k in meta
        if k not in ("preprocessing", "route_cache", "memory_bytes", "storage", "land_bounds")
    } == {
        "name": "alpha",
        "crs": "EPSG:3006",
        "bounds": [600000.0, 6699900.0, 600120.0, 6700000.0],
        "resolution": [10.0, 10.0],
        "shape": [10, 12],
        "width": 12,
        "height": 10,
        "dtype": "uint8",
        "nodata": None,
        "max_cost": 90,
        "no_go_share": 0.075,
        "source": "alpha.tif",
        "has_elevation": False,
        "layers": None,
    }
    x0, y0, x1, y1 = meta["land_bounds"]  # the largest passable region, inside the raster
    assert 600000.0 <= x0 < x1 <= 600120.0 and 6699900.0 <= y0 < y1 <= 6700000.0


def test_info_folder_and_bad_file(tmp_path):
    folder = good_folder(tmp_path / "rasters")
    result = run("info", str(folder))
    assert result.returncode == 0, result.stderr
    assert [m["name"] for m in json.loads(result.stdout)] == ["alpha", "beta-2"]
    bad = float32(tmp_path)
    result = run("info", str(bad))
    assert result.returncode == 2 and result.stdout == ""
    assert (
        f"costrasterkit info: error: raster file {str(bad)!r}: has dtype float32" in result.stderr
    )


def test_version():
    result = run("--version")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"costrasterkit {service.__version__}"


def test_no_command_is_a_usage_error():
    result = run()
    assert result.returncode == 2 and "usage: costrasterkit" in result.stderr
