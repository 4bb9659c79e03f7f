"""Warm-up: every kernel specialisation a request uses is compiled before /readyz says
ready, and /healthz answers before that (liveness while the kernels compile)."""

from __future__ import annotations

import httpx

from bench.bench_first_request import compiled_per_kind
from service.config import Settings
from service.engine.warm import warm_up
from tests.conftest import Server


def test_no_request_kind_compiles_after_the_warm_up():
    """Each request kind of the first-request bench, on the default rasters: no new
    numba specialisation (dtype, layout, read-only flag) after ``warm_up``."""
    warm_up()
    with (
        Server(Settings(warm_kernels=False)) as server,
        httpx.Client(base_url=server.url, timeout=120) as client,
    ):
        compiled = {}
        for label, _ms, statuses, new in compiled_per_kind(client):
            assert statuses == (200, 200), (label, statuses)
            if new:
                compiled[label] = new
    assert compiled == {}


def test_healthz_answers_while_warming_and_readyz_waits(tmp_path):
    from tests.conftest import corridor, write_raster

    folder = tmp_path / "rasters"
    folder.mkdir()
    write_raster(folder / "corridor.tif", corridor())
    with Server(Settings(rasters=folder, warm_kernels=False)) as server:
        state = server.app.state.service
        state.warm.clear()  # as while the background warm-up runs
        assert httpx.get(server.url + "/healthz").status_code == 200
        r = httpx.get(server.url + "/readyz")
        assert r.status_code == 503 and r.json()["code"] == "not_ready"
        assert "warming up" in r.json()["detail"]
        state.warm.set()
        assert httpx.get(server.url + "/readyz").status_code == 200
