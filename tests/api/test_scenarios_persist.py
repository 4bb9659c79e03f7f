"""Nothing lost: scenarios survive a restart, a reload, and a SIGKILL in the middle of PUTs."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import threading
import time

import httpx
import numpy as np
import pytest
from conftest import ORIGIN, Server, served_folder, write_raster
from postgres import postgres_server, postgres_url  # noqa: F401 - fixtures

from service.config import Settings
from tests.cli.test_cli import CLI, env, free_port, wait_healthy

X0, Y0 = ORIGIN


@pytest.fixture(params=["sqlite", "postgres"])
def state(request, tmp_path) -> dict:
    """The store settings of one backend: SQLite under a folder, or a real PostgreSQL."""
    if request.param == "sqlite":
        return {"state_dir": tmp_path / "state"}
    return {"state_dir": tmp_path / "unused", "state_url": request.getfixturevalue("postgres_url")}


def box(row, col):
    x, y = X0 + 10 * col + 2, Y0 - 10 * row - 8
    ring = [[x, y], [x + 6, y], [x + 6, y + 6], [x, y + 6], [x, y]]
    return {"type": "Polygon", "coordinates": [ring]}


def obstacles(tag: int, count: int) -> list[dict]:
    """``count`` one-cell obstacles; ``tag`` picks the effect so each PUT is recognisable."""
    return [
        {"id": f"o{i}", "geometry": box(i % 40, (i // 40) * 2), "effect": {"add": tag}}
        for i in range(count)
    ]


def test_restart_and_reload_keep_scenarios(tmp_path, state):
    folder = served_folder(tmp_path / "rasters")
    settings = Settings(rasters=folder, warm_kernels=False, **state)
    body = {"obstacles": [{"id": "gap", "geometry": box(5, 8), "effect": "no_go"}]}
    route = {
        "start": [X0 + 5, Y0 - 55],
        "destination": [X0 + 115, Y0 - 55],
        "scenario": "blown",
    }
    with Server(settings) as s:
        assert httpx.put(f"{s.url}/rasters/corridor/scenarios/blown", json=body).status_code == 200
        assert (
            httpx.post(f"{s.url}/rasters/corridor/route", json=route).json()["code"] == "no_route"
        )
    with Server(settings) as s:
        got = httpx.get(f"{s.url}/rasters/corridor/scenarios/blown").json()
        assert got["obstacles"][0]["id"] == "gap" and got["stale"] is False
        assert (
            httpx.post(f"{s.url}/rasters/corridor/route", json=route).json()["code"] == "no_route"
        )
        # A reload with the file unchanged keeps the scenario applied ...
        s.app.state.service.reload()
        assert (
            httpx.post(f"{s.url}/rasters/corridor/route", json=route).json()["code"] == "no_route"
        )
        # ... a reload that changes the file marks it stale: reported, and refused.
        write_raster(folder / "corridor.tif", np.full((10, 12), 5, dtype=np.uint8))
        s.app.state.service.reload()
        assert httpx.get(f"{s.url}/rasters/corridor/scenarios/blown").json()["stale"] is True
        r = httpx.post(f"{s.url}/rasters/corridor/route", json=route)
        assert r.status_code == 409 and r.json()["code"] == "scenario_stale"
        # PUT again: applied to the raster now loaded.
        assert httpx.put(f"{s.url}/rasters/corridor/scenarios/blown", json=body).status_code == 200
        assert httpx.post(f"{s.url}/rasters/corridor/route", json=route).status_code == 200


def test_sigkill_during_puts_leaves_one_whole_scenario(tmp_path, state):
    folder = tmp_path / "rasters"
    folder.mkdir()
    write_raster(folder / "field.tif", np.full((400, 400), 20, dtype=np.uint8))
    environ = env(
        COSTRASTERKIT_RASTERS=str(folder),
        **{f"COSTRASTERKIT_{k.upper()}": str(v) for k, v in state.items()},
        COSTRASTERKIT_WARM_KERNELS="false",
        COSTRASTERKIT_ACCESS_LOG="false",
    )
    put = {tag: obstacles(tag, 100) for tag in range(1, 9)}
    rng = random.Random(15)
    for attempt in range(3):
        port = free_port()
        log = tmp_path / f"serve{attempt}.log"
        with log.open("w") as out:
            proc = subprocess.Popen(
                [*CLI, "serve", "--port", str(port)],
                stdout=out,
                stderr=subprocess.STDOUT,
                env=environ,
            )
        try:
            wait_healthy(proc, port, log)
            url = f"http://127.0.0.1:{port}/rasters/field/scenarios/big"
            stop = threading.Event()

            def fire(url=url, stop=stop):
                with httpx.Client(timeout=10) as client:
                    tag = 1
                    while not stop.is_set():
                        try:
                            client.put(url, json={"obstacles": put[tag]})
                        except httpx.TransportError:
                            return
                        tag = tag % 8 + 1

            thread = threading.Thread(target=fire)
            thread.start()
            time.sleep(rng.uniform(0.3, 1.5))
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
            stop.set()
            thread.join(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        # Restart: the scenario is absent (killed before the first commit) or one PUT whole.
        port = free_port()
        log = tmp_path / f"check{attempt}.log"
        with log.open("w") as out:
            proc = subprocess.Popen(
                [*CLI, "serve", "--port", str(port)],
                stdout=out,
                stderr=subprocess.STDOUT,
                env=environ,
            )
        try:
            wait_healthy(proc, port, log)
            got = httpx.get(f"http://127.0.0.1:{port}/rasters/field/scenarios/big", timeout=10)
            if got.status_code == 404:
                assert attempt == 0
                continue
            stored = [
                {k: v for k, v in o.items() if k != "changed" and v is not None}
                for o in got.json()["obstacles"]
            ]
            assert any(stored == body for body in put.values())
            assert got.json()["cells_changed"] == 100
        finally:
            proc.terminate()
            proc.wait(timeout=15)


def test_a_second_process_sees_a_put_before_its_next_answer(tmp_path, state):
    """Two services on one state folder (as worker processes would be): a PUT or DELETE
    on one is seen by the other's next query (SQLite's data_version, checked per lookup)."""
    folder = served_folder(tmp_path / "rasters")
    settings = Settings(rasters=folder, warm_kernels=False, **state)
    body = {"obstacles": [{"id": "gap", "geometry": box(5, 8), "effect": "no_go"}]}
    route = {"start": [X0 + 5, Y0 - 55], "destination": [X0 + 115, Y0 - 55], "scenario": "s"}
    with Server(settings) as one, Server(settings) as two:
        assert httpx.post(f"{two.url}/rasters/corridor/route", json=route).status_code == 404
        assert httpx.put(f"{one.url}/rasters/corridor/scenarios/s", json=body).status_code == 200
        assert (
            httpx.post(f"{two.url}/rasters/corridor/route", json=route).json()["code"] == "no_route"
        )
        body["obstacles"][0]["effect"] = {"add": 1}
        assert httpx.put(f"{one.url}/rasters/corridor/scenarios/s", json=body).status_code == 200
        assert httpx.post(f"{two.url}/rasters/corridor/route", json=route).status_code == 200
        assert httpx.delete(f"{two.url}/rasters/corridor/scenarios/s").status_code == 200
        assert httpx.post(f"{one.url}/rasters/corridor/route", json=route).status_code == 404
