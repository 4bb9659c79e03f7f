"""Shared fixtures: GeoTIFFs made on the fly, and a real uvicorn serving them."""

from __future__ import annotations

import asyncio
import concurrent.futures
import os
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
import rasterio
import uvicorn
from affine import Affine

from service.api.app import create_app
from service.config import Settings

# Scenarios a test puts (the fuzzer does) go to a folder of this run, never to the
# user's state folder: every Settings() made here reads COSTRASTERKIT_STATE_DIR.
os.environ.setdefault(
    "COSTRASTERKIT_STATE_DIR", tempfile.mkdtemp(prefix="costrasterkit-test-state-")
)

REPO = Path(__file__).resolve().parents[1]
DEFAULT_RASTERS = REPO / "rasters"

#: Upper-left corner of the test rasters, in SWEREF 99 TM.
ORIGIN = (600_000.0, 6_700_000.0)


def write_raster(
    path: Path,
    values: np.ndarray,
    res: tuple[float, float] = (10.0, 10.0),
    crs: str | None = "EPSG:3006",
    tags: dict | None = None,
    nodata: float | None = None,
    origin: tuple[float, float] = ORIGIN,
    transform: Affine | None = None,
) -> Path:
    """Write ``values`` (2-D, or 3-D for several bands) as a GeoTIFF and return its path."""
    values = np.asarray(values)
    bands = values if values.ndim == 3 else values[None]
    profile = {
        "driver": "GTiff",
        "width": bands.shape[2],
        "height": bands.shape[1],
        "count": bands.shape[0],
        "dtype": bands.dtype,
        "nodata": nodata,
        "transform": transform or Affine(res[0], 0, origin[0], 0, -res[1], origin[1]),
    }
    if crs is not None:
        profile["crs"] = crs
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(bands)
        if tags:
            dst.update_tags(**tags)
    return path


@pytest.fixture
def make_raster(tmp_path: Path) -> Callable[..., Path]:
    """Factory: ``make_raster("name", array, res=..., ...)`` -> path in a fresh folder."""
    folder = tmp_path / "rasters"
    folder.mkdir()

    def make(name: str, values, **kwargs) -> Path:
        return write_raster(folder / f"{name}.tif", values, **kwargs)

    return make


def corridor() -> np.ndarray:
    """10 x 12 field of cost 60 with a cheap row (cost 0) and a NO-GO wall with a gap."""
    a = np.full((10, 12), 60, dtype=np.uint8)
    a[5, :] = 0
    a[:, 8] = 90
    a[5, 8] = 0
    return a


def corridor_heights() -> np.ndarray:
    """The corridor's elevation: flat, with a 6 m ridge along row 3 west of the wall."""
    z = np.zeros((10, 12), dtype=np.float32)
    z[3, :8] = 6.0
    return z


def served_folder(folder: Path) -> Path:
    """The rasters the API tests serve: a corridor (with elevation), a wall, non-square
    pixels, a tagged one."""
    folder.mkdir(parents=True, exist_ok=True)
    write_raster(folder / "corridor.tif", corridor())
    write_raster(folder / "corridor.elevation.tif", corridor_heights())
    wall = np.full((8, 8), 10, dtype=np.uint8)
    wall[:, 4] = 90
    write_raster(folder / "walled.tif", wall)
    diag = np.zeros((6, 6), dtype=np.uint8)
    for i in range(6):
        diag[i, 5 - i] = 90  # a diagonal chain: passable only by corner cutting
    write_raster(folder / "diagonal.tif", diag)
    write_raster(folder / "oblong.tif", np.full((4, 6), 30, dtype=np.uint8), res=(10.0, 20.0))
    tagged = np.full((5, 5), 100, dtype=np.uint16)
    tagged[0, 0] = 200
    write_raster(folder / "tagged.tif", tagged, tags={"COSTRASTERKIT_MAX_COST": "200"})
    return folder


class Server:
    """A real uvicorn in a background thread on a free loopback port."""

    def __init__(self, settings: Settings) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        config = uvicorn.Config(
            create_app(settings),
            host="127.0.0.1",
            port=self.port,
            log_level="warning",
            lifespan="on",
        )
        self.server = uvicorn.Server(config)
        self.app = config.app
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self.server.serve())
        except SystemExit as exc:  # uvicorn exits when the lifespan fails to start
            self.exit_code = exc.code

    def call_soon(self, coroutine) -> concurrent.futures.Future:
        """Run a coroutine on the server's own event loop (e.g. to occupy its pool)."""
        return asyncio.run_coroutine_threadsafe(coroutine, self.loop)

    def __enter__(self) -> Server:
        self.thread.start()
        deadline = time.monotonic() + 240  # a cold numba cache compiles every kernel first
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("uvicorn did not start")
            time.sleep(0.02)
        # The kernels compile in the background (/healthz answers meanwhile): tests start
        # once they are warm, as a load balancer waits for /readyz.
        while not self.app.state.service.warm.wait(0.1):
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the kernels did not warm up")
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def server(tmp_path_factory) -> Iterator[Server]:
    """Serves the test rasters (see :func:`served_folder`)."""
    folder = served_folder(tmp_path_factory.mktemp("served") / "rasters")
    with Server(Settings(rasters=folder)) as s:
        yield s


@pytest.fixture(scope="session")
def default_server() -> Iterator[Server]:
    """Serves the repository's rasters/ (the embedded default raster)."""
    with Server(Settings(rasters=DEFAULT_RASTERS)) as s:
        yield s


@pytest.fixture
def api(server: Server) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=30) as client:
        yield client
