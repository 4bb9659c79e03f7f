"""The service over HTTP: a real uvicorn in its own process, driven with httpx keep-alive.

* start-up: process spawn to ``/healthz``, and to landmark tables ready;
* single resistance requests per second: units walking toward their destinations
  (each step starts where the last one ended, as a simulator would ask), over
  ``concurrency`` keep-alive connections, driven by :mod:`bench.loadgen` (and, for
  comparison, by httpx, which is slower than the server here); and cold random pairs
  (no reuse possible);
* a batch of 1000 units per simulation step: the first step (every search fresh) and
  the following ones (the units' trees reused).
"""

from __future__ import annotations

import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np

from bench import loadgen
from bench.measure import timed

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServerProcess:
    """``costrasterkit serve`` on a free loopback port, in a child process."""

    def __init__(self, rasters: Path, env: dict | None = None) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = {
            **os.environ,
            "PYTHONPATH": str(REPO),
            "COSTRASTERKIT_RASTERS": str(rasters),
            "COSTRASTERKIT_PORT": str(self.port),
            **(env or {}),
        }

    def __enter__(self) -> ServerProcess:
        self.began = time.perf_counter()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.cli", "serve"],
            env=self.env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.ready_s = self._wait(lambda c: c.get("/healthz").status_code == 200)
        # /healthz answers at once; kernels compile (or load) until /readyz says ready,
        # and nothing is timed before that.
        self.warm_s = self._wait(lambda c: c.get("/readyz").status_code == 200, timeout=600)
        return self

    def _wait(self, ok, timeout: float = 120.0) -> float:
        deadline = time.perf_counter() + timeout
        with httpx.Client(base_url=self.url, timeout=5) as client:
            while time.perf_counter() < deadline:
                if self.proc.poll() is not None:
                    raise RuntimeError("the server exited during start-up")
                try:
                    if ok(client):
                        return time.perf_counter() - self.began
                except httpx.TransportError:
                    pass
                time.sleep(0.02)
        raise RuntimeError("the server did not become ready in time")

    def wait_preprocessed(self, name: str) -> float:
        return self._wait(
            lambda c: (
                c.get(f"/rasters/{name}").json()["preprocessing"]["state"]
                in ("ready", "off", "failed")
            ),
            timeout=600,
        )

    def __exit__(self, *exc) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:  # pragma: no cover
            self.proc.kill()


def units(raster, count: int, seed: int, max_cells: int = 200) -> list[dict]:
    """Seeded units on passable ground of one region, each with a destination nearby."""
    rng = np.random.default_rng(seed)
    labels = raster.components(False)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    region = labels == sizes.argmax()
    cells = np.argwhere(region)
    out = []
    while len(out) < count:
        a = cells[rng.integers(len(cells))]
        b = a + rng.integers(-max_cells, max_cells + 1, size=2)
        rows, cols = region.shape
        if not (0 <= b[0] < rows and 0 <= b[1] < cols) or not region[tuple(b)]:
            continue
        out.append(
            {
                "start": list(raster.cell_centre(*a)),
                "destination": list(raster.cell_centre(*b)),
                "time_step_s": 60,
                "max_speed_mps": 4,
            }
        )
    return out


async def _walk(
    url: str, bodies: list[dict], requests: int, concurrency: int, path: str
) -> tuple[float, int]:
    """Send ``requests`` resistance requests; each unit's next start is its last position."""
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=60) as client:
        queue: asyncio.Queue[int] = asyncio.Queue()
        for i in range(requests):
            queue.put_nowait(i % len(bodies))
        failures = 0

        async def worker():
            nonlocal failures
            while not queue.empty():
                unit = queue.get_nowait()
                r = await client.post(path, json=bodies[unit])
                if r.status_code != 200:
                    failures += 1
                elif "position" in r.json():
                    bodies[unit] = {**bodies[unit], "start": r.json()["position"]}

        began = time.perf_counter()
        await asyncio.gather(*(worker() for _ in range(concurrency)))
        return time.perf_counter() - began, failures


def requests_per_second(
    url: str,
    name: str,
    bodies: list[dict],
    requests: int,
    concurrency: int = 8,
    client: str = "light",
) -> dict:
    """Units walking: request ``i`` is unit ``i % len(bodies)``'s next time step."""
    bodies = [dict(b) for b in bodies]
    path = f"/rasters/{name}/resistance"
    if client == "httpx":
        seconds, failures = asyncio.run(_walk(url, bodies, requests, concurrency, path))
    else:
        failures = 0

        def answered(i, status, raw):
            nonlocal failures
            if status != 200:
                failures += 1
                return
            unit = i % len(bodies)
            bodies[unit] = {**bodies[unit], "start": json.loads(raw)["position"]}

        port = int(url.rsplit(":", 1)[1])
        seconds = loadgen.run(
            port, path, lambda i: bodies[i % len(bodies)], answered, requests, concurrency
        )
    return {
        "requests": requests,
        "seconds": seconds,
        "per_second": requests / seconds,
        "failures": failures,
        "concurrency": concurrency,
        "client": client,
    }


def batch_steps(url: str, name: str, bodies: list[dict], steps: int) -> dict:
    """One batch request per simulation step; positions carried from step to step."""
    bodies = [dict(b) for b in bodies]
    times = []
    with httpx.Client(base_url=url, timeout=120) as client:
        for _ in range(steps):
            got = timed(
                lambda: client.post(f"/rasters/{name}/resistance/batch", json={"queries": bodies}),
                1,
            )
            result = got.value.json()
            assert got.value.status_code == 200 and result["failed"] == 0, result
            for body, item in zip(bodies, result["results"]):
                body["start"] = item["position"]
            times.append(got.median)
        cache = client.get(f"/rasters/{name}").json()["route_cache"]
    return {
        "units": len(bodies),
        "first_s": times[0],
        "later_s": times[1:],
        "later_median_s": statistics.median(times[1:]) if len(times) > 1 else None,
        "route_cache": cache,
    }
