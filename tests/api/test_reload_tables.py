"""A reloaded file whose costs changed: its landmark tables are customised from the old
ones (not rebuilt), routes on it stay exact, and scenarios that lower costs get tables
of their own; through a real uvicorn."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from service.config import Settings
from service.engine.reference import reference_route_cost
from service.raster.memory import encode_costs
from tests.conftest import ORIGIN, Server, write_raster

MAX_COST = 90
TOKEN = "reload-token"
SETTINGS = {"landmarks": 4, "landmark_min_cells": 0, "landmark_min_region": 4}


def terrain(seed: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    values = rng.choice(np.array([10, 30, 60, 80], dtype=np.uint8), size=(40, 50))
    values[15, 3:45] = 90  # a river with a ford near its end
    return values


def ready(client: httpx.Client, name: str, timeout: float = 30.0) -> dict:
    deadline = time.monotonic() + timeout
    while True:
        prep = client.get(f"/rasters/{name}").json()["preprocessing"]
        if prep["state"] == "ready" or time.monotonic() > deadline:
            return prep
        time.sleep(0.05)


def expected_cost(values: np.ndarray, start, dest) -> float:
    codes, lut = encode_costs(values, MAX_COST, None)
    return reference_route_cost(lut[codes], start, dest, (10.0, 10.0))


def route_cost(client, name, start, dest, **extra) -> float:
    body = {"start": [start[1], start[0]], "destination": [dest[1], dest[0]], "crs": "pixel"}
    answer = client.post(f"/rasters/{name}/route", json={**body, **extra})
    assert answer.status_code == 200, answer.text
    return answer.json()["cost_m"]


PAIRS = [((2, 2), (38, 47)), ((26, 5), (3, 40)), ((14, 0), (16, 49)), ((38, 2), (12, 22))]


def test_a_changed_file_gets_customised_tables_and_exact_routes(tmp_path):
    folder = tmp_path / "rasters"
    folder.mkdir()
    values = terrain()
    write_raster(folder / "land.tif", values)
    settings = Settings(rasters=folder, cache_dir=tmp_path / "cache", token=TOKEN, **SETTINGS)
    auth = {"Authorization": f"Bearer {TOKEN}"}
    with Server(settings) as s, httpx.Client(base_url=s.url, timeout=30, headers=auth) as c:
        first = ready(c, "land")
        assert first["state"] == "ready" and "customised" not in first
        changed = values.copy()
        changed[10:20, 20:24] = 0  # a bridge and its approaches: costs fall
        changed[30:34, 0:10] = 90  # and a new NO-GO block
        write_raster(folder / "land.tif", changed)
        assert c.post("/admin/reload").status_code == 200
        prep = ready(c, "land")
        assert prep["state"] == "ready" and prep.get("customised") is True, prep
        for start, dest in PAIRS:
            want = expected_cost(changed, start, dest)
            assert route_cost(c, "land", start, dest) == pytest.approx(want, rel=1e-9)
        # The same file once more: its customised tables come back from the cache.
        assert c.post("/admin/reload").status_code == 200
        again = ready(c, "land")
        assert again["state"] == "ready" and again.get("cache") == "mapped", again


def test_a_scenario_that_lowers_costs_gets_its_own_tables(tmp_path):
    folder = tmp_path / "rasters"
    folder.mkdir()
    values = terrain(8)
    write_raster(folder / "land.tif", values)
    settings = Settings(rasters=folder, state_dir=tmp_path / "state", **SETTINGS)
    with Server(settings) as s, httpx.Client(base_url=s.url, timeout=30) as c:
        assert ready(c, "land")["state"] == "ready"
        x, y = ORIGIN[0] + 22 * 10 + 5, ORIGIN[1] - 15 * 10 - 5
        bridge = {"type": "Point", "coordinates": [x, y]}
        put = c.put(
            "/rasters/land/scenarios/ex/obstacles/bridge",
            json={"id": "bridge", "geometry": bridge, "radius_m": 25, "effect": "go"},
        )
        assert put.status_code in (200, 201), put.text
        assert put.json()["landmarks"] == "customised"
        deadline = time.monotonic() + 30
        while not c.get("/rasters/land/scenarios/ex").json()["landmarks_ready"]:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        scenario = c.get("/rasters/land/scenarios/ex").json()
        assert scenario["bytes"] >= 40 * 50 * 4 * 4  # its own copy of the tables
        info = c.get("/rasters/land").json()["scenarios"]["ex"]
        assert info["landmarks"] == "customised"
        changed = values.copy()
        for col, row in scenario["obstacles"][0]["changed"]["cell_list"]:
            changed[row, col] = 0  # "go": cost 0
        assert np.count_nonzero(changed != values) > 0
        for start, dest in PAIRS:
            want = expected_cost(changed, start, dest)
            got = route_cost(c, "land", start, dest, scenario="ex")
            assert got == pytest.approx(want, rel=1e-9)
            assert got <= route_cost(c, "land", start, dest) + 1e-9
