"""Bounded mixed load against a real ``costrasterkit serve`` on loopback.

Starts the service as a subprocess on a free port (or uses --url), then for --seconds
runs --concurrency asyncio workers with keep-alive httpx clients sending a mix of
single resistance queries, batches (if the service has the batch endpoint), long
routes and way points. Prints throughput, p50/p99 per endpoint, error counts by code
(deliberate 503s counted apart) and the server's memory before and after.

    python -m bench.load --seconds 60 --concurrency 16

Loopback only; every loop is bounded in time and count.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[1]
RASTER = "goteborg"


def land_cells(count: int = 4000, seed: int = 7) -> list[tuple[int, int]]:
    """``(col, row)`` of passable cells in the largest connected land area of the raster."""
    import numpy as np
    import rasterio
    from scipy import ndimage

    with rasterio.open(REPO / "rasters" / f"{RASTER}.tif") as src:
        values = src.read(1)
    labels, _ = ndimage.label(values < 90)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    rows, cols = np.nonzero(labels == sizes.argmax())
    pick = np.random.default_rng(seed).choice(len(rows), size=count, replace=False)
    return [(int(cols[i]), int(rows[i])) for i in pick]


LAND = land_cells()


def rss_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(port: int) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("COSTRASTERKIT_")}
    env.update(COSTRASTERKIT_ACCESS_LOG="false")
    proc = subprocess.Popen(
        [sys.executable, "-m", "service.cli", "serve", "--port", str(port)],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            time.sleep(0.1)
    proc.kill()
    raise SystemExit("the service did not start within 60 s")


def near(rng: random.Random, anchor: tuple[int, int] | None = None) -> list[int]:
    """A land cell; with ``anchor``, one of the closest few to it (a short unit move)."""
    if anchor is None:
        return list(rng.choice(LAND))
    close = sorted(LAND, key=lambda c: abs(c[0] - anchor[0]) + abs(c[1] - anchor[1]))[:8]
    return list(rng.choice(close))


def unit_step(rng: random.Random) -> dict:
    start = near(rng)
    return {
        "start": start,
        "destination": near(rng, tuple(start)),
        "crs": "pixel",
        "time_step_s": 60,
        "max_speed_mps": 4,
    }


def request_for(kind: str, rng: random.Random) -> tuple[str, dict]:
    """Resistance: a unit toward its next way point nearby; routes: across the area."""
    base = f"/rasters/{RASTER}"
    if kind == "resistance":
        return f"{base}/resistance", unit_step(rng)
    if kind == "batch":
        return f"{base}/resistance/batch", {"queries": [unit_step(rng) for _ in range(100)]}
    a, b = rng.sample(LAND, 2)
    return f"{base}/{kind}", {"start": list(a), "destination": list(b), "crs": "pixel"}


MIX = ["resistance"] * 85 + ["batch"] * 5 + ["waypoints"] * 5 + ["route"] * 5


async def worker(url, seed, mix, results, stop_at):
    rng = random.Random(seed)
    async with httpx.AsyncClient(base_url=url, timeout=60) as client:
        while time.monotonic() < stop_at:
            kind = rng.choice(mix)
            path, body = request_for(kind, rng)
            t0 = time.perf_counter()
            try:
                resp = await client.post(path, json=body)
                code = resp.json().get("code") if resp.status_code >= 400 else None
                results.append((kind, resp.status_code, code, time.perf_counter() - t0))
            except httpx.HTTPError as exc:
                results.append((kind, 0, type(exc).__name__, time.perf_counter() - t0))


async def probe_health(url, stop_at, latencies):
    """/healthz every 50 ms during the run: the event loop must stay free."""
    async with httpx.AsyncClient(base_url=url, timeout=10) as client:
        while time.monotonic() < stop_at:
            t0 = time.perf_counter()
            resp = await client.get("/healthz")
            latencies.append((resp.status_code, time.perf_counter() - t0))
            await asyncio.sleep(0.05)


def report(results, seconds, before, after, health=()) -> dict:
    by_kind = defaultdict(list)
    errors = Counter()
    for kind, status, code, latency in results:
        by_kind[kind].append(latency)
        if status != 200:
            errors[f"{status} {code}"] += 1
    out = {
        "seconds": seconds,
        "requests": len(results),
        "throughput_rps": round(len(results) / seconds, 1),
        "endpoints": {},
        "errors": dict(errors),
        "rss_kib_before": before,
        "rss_kib_after": after,
    }
    if health:
        lat = sorted(s for _, s in health)
        out["healthz"] = {
            "count": len(lat),
            "p50_ms": round(1000 * statistics.median(lat), 2),
            "p99_ms": round(1000 * lat[min(len(lat) - 1, int(0.99 * len(lat)))], 2),
            "max_ms": round(1000 * lat[-1], 2),
            "not_200": sum(1 for code, _ in health if code != 200),
        }
    for kind, lat in sorted(by_kind.items()):
        lat.sort()
        out["endpoints"][kind] = {
            "count": len(lat),
            "p50_ms": round(1000 * statistics.median(lat), 2),
            "p99_ms": round(1000 * lat[min(len(lat) - 1, int(0.99 * len(lat)))], 2),
        }
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--concurrency", type=int, default=16)
    p.add_argument("--url", help="use a running service instead of starting one")
    p.add_argument(
        "--mix",
        default="mixed",
        choices=["mixed", "long-routes"],
        help="long-routes: only cross-area routes, to keep both cores busy",
    )
    args = p.parse_args(argv)
    proc = None
    url = args.url
    if url is None:
        port = free_port()
        proc = start_service(port)
        url = f"http://127.0.0.1:{port}"
    try:
        doc = httpx.get(f"{url}/openapi.json", timeout=10).json()
        has_batch = "/rasters/{name}/resistance/batch" in doc["paths"]
        mix = MIX if has_batch else [k for k in MIX if k != "batch"]
        if args.mix == "long-routes":
            mix = ["route"]
        before = rss_kib(proc.pid) if proc else -1
        results: list = []
        stop_at = time.monotonic() + args.seconds

        health: list = []

        async def run():
            await asyncio.gather(
                probe_health(url, stop_at, health),
                *(worker(url, i, mix, results, stop_at) for i in range(args.concurrency)),
            )

        t0 = time.monotonic()
        asyncio.run(run())
        elapsed = time.monotonic() - t0
        after = rss_kib(proc.pid) if proc else -1
        print(json.dumps(report(results, elapsed, before, after, health), indent=2))
        bad = [r for r in results if r[1] not in (200, 503)]
        return 1 if bad else 0
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)


if __name__ == "__main__":
    sys.exit(main())
