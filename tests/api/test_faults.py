"""Faults under way: reload under load, a client that hangs up mid-route."""

from __future__ import annotations

import json
import socket
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from service.config import Settings
from tests.conftest import Server, write_raster

TOKEN = "t0ken"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def field(rows: int = 300, cols: int = 300, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 60, size=(rows, cols)).astype(np.uint8)
    values[rng.random((rows, cols)) < 0.1] = 90
    values[0, :] = values[-1, :] = values[:, 0] = values[:, -1] = 0  # a ring road
    return values


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    folder = tmp_path / "rasters"
    folder.mkdir()
    write_raster(folder / "field.tif", field())
    write_raster(folder / "other.tif", field(seed=2))
    return folder


def test_reload_under_load_fails_no_request(folder):
    body = {
        "start": [0, 0],
        "destination": [299, 299],
        "crs": "pixel",
        "time_step_s": 60,
        "max_speed_mps": 4,
    }
    failures: list = []
    counts = {"ok": 0}
    stop = threading.Event()

    def hammer(name: str) -> None:
        with httpx.Client(base_url=server.url, headers=AUTH, timeout=30) as c:
            while not stop.is_set():
                resp = c.post(f"/rasters/{name}/resistance", json=body)
                if resp.status_code != 200:
                    failures.append((resp.status_code, resp.text))
                else:
                    counts["ok"] += 1

    with Server(Settings(rasters=folder, token=TOKEN, queue_limit=64)) as server:
        threads = [threading.Thread(target=hammer, args=(n,)) for n in ("field", "other") * 2]
        for t in threads:
            t.start()
        reloads = 0
        with httpx.Client(base_url=server.url, headers=AUTH, timeout=60) as admin:
            deadline = time.monotonic() + 4
            while time.monotonic() < deadline:
                resp = admin.post("/admin/reload")
                assert resp.status_code in (200, 409), resp.text  # 409: one already running
                reloads += resp.status_code == 200
        stop.set()
        for t in threads:
            t.join(timeout=30)
    assert not failures, failures[:3]
    assert reloads >= 2 and counts["ok"] > 20


def test_client_hanging_up_mid_route_leaks_no_work(folder):
    body = json.dumps({"start": [0, 0], "destination": [299, 299], "crs": "pixel"}).encode()
    request = (
        b"POST /rasters/field/route HTTP/1.1\r\nHost: t\r\nContent-Type: "
        b"application/json\r\nContent-Length: " + str(len(body)).encode() + b"\r\n\r\n" + body
    )
    with Server(Settings(rasters=folder, request_threads=1, queue_limit=4)) as server:
        for _ in range(20):
            with socket.create_connection(("127.0.0.1", server.port)) as sock:
                sock.sendall(request)
            # closed at once, before the answer
        pool = server.app.state.pool
        deadline, idle_since = time.monotonic() + 30, None
        while time.monotonic() < deadline:  # idle for half a second: all hang-ups handled
            if pool.in_flight:
                idle_since = None
            elif idle_since is None:
                idle_since = time.monotonic()
            elif time.monotonic() - idle_since > 0.5:
                break
            time.sleep(0.02)
        assert pool.in_flight == 0
        with httpx.Client(base_url=server.url, timeout=30) as c:
            assert c.get("/healthz").status_code == 200
            assert (
                c.post(
                    "/rasters/field/route",
                    content=body,
                    headers={"content-type": "application/json"},
                ).status_code
                == 200
            )
