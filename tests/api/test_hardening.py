"""Access, limits, overload, reload, bad-file policy and observability, on a real uvicorn."""

from __future__ import annotations

import json
import logging
import shutil
import threading
from pathlib import Path

import httpx
import numpy as np
import pytest

from service.api.pool import WorkerPool
from service.config import Settings
from service.errors import Overloaded, RequestTimeout
from tests.conftest import Server, corridor, write_raster

TOKEN = "s3cret-token"
ROUTE = {"start": [0, 5], "destination": [11, 5], "crs": "pixel"}


def check_error(resp: httpx.Response, status: int, code: str, *needles: str) -> dict:
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"detail", "code"} and body["code"] == code, body
    for needle in needles:
        assert needle in body["detail"], body
    return body


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    folder = tmp_path / "rasters"
    folder.mkdir()
    write_raster(folder / "corridor.tif", corridor())
    return folder


def serve(folder: Path, **settings) -> Server:
    return Server(Settings(rasters=folder, **settings))


# -- access -----------------------------------------------------------------------------


def test_token_protects_every_data_endpoint(folder):
    with serve(folder, token=TOKEN) as s, httpx.Client(base_url=s.url) as c:
        # Liveness, and pages and documents without data, stay open: the map page and
        # /docs ask for the token themselves.
        for path in ("/healthz", "/", "/map", "/docs", "/openapi.json", "/static/map.css"):
            assert c.get(path).status_code == 200, path
        doc = c.get("/openapi.json").json()
        assert doc["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
        assert doc["paths"]["/rasters"]["get"]["security"] == [{"bearer": []}]
        for path in (
            "/rasters",
            "/rasters/corridor",
            "/readyz",
            "/metrics",
            "/rasters/corridor/preview.png",
            "/rasters/corridor/line?start=0,0&destination=1,1",
        ):
            resp = c.get(path)
            check_error(resp, 401, "unauthorized", "Authorization: Bearer")
            assert resp.headers["www-authenticate"] == "Bearer"
            check_error(
                c.get(path, headers={"Authorization": "Bearer wrong"}),
                401,
                "unauthorized",
                "not valid",
            )
        check_error(c.post("/rasters/corridor/route", json=ROUTE), 401, "unauthorized")
        good = {"Authorization": f"Bearer {TOKEN}"}
        assert c.get("/rasters", headers=good).status_code == 200
        assert c.post("/rasters/corridor/route", json=ROUTE, headers=good).status_code == 200


def test_admin_needs_a_configured_token(folder):
    with serve(folder) as s, httpx.Client(base_url=s.url) as c:
        check_error(c.post("/admin/reload"), 403, "admin_disabled", "COSTRASTERKIT_TOKEN")
        check_error(
            c.post("/admin/reload", headers={"Authorization": "Bearer x"}), 403, "admin_disabled"
        )


@pytest.mark.parametrize(
    "name",
    [
        "..",
        "..%2F..%2Fetc%2Fpasswd",
        "%2Fetc%2Fpasswd",
        "corridor.tif",
        "C:%5Cwindows",
        "corridor%00",
    ],
)
def test_path_traversal_names_never_reach_the_disk(folder, name, tmp_path):
    secret = tmp_path / "secret.tif"
    shutil.copy(folder / "corridor.tif", secret)
    with serve(folder) as s, httpx.Client(base_url=s.url) as c:
        for path, params in (
            (f"/rasters/{name}", {}),
            (f"/rasters/{name}/route", {"start": "0,0", "destination": "1,1"}),
        ):
            resp = c.get(path, params=params)
            if resp.request.url.path == "/":  # the client resolved "/rasters/.." to the map page
                assert resp.headers["content-type"].startswith("text/html")
                continue
            assert resp.status_code == 404 and resp.json()["code"] in (
                "raster_not_found",
                "not_found",
            )
        assert c.get("/rasters").json()[0]["name"] == "corridor"


def test_cors_is_off_unless_configured(folder):
    preflight = {"Origin": "http://example.test", "Access-Control-Request-Method": "POST"}
    with serve(folder) as s, httpx.Client(base_url=s.url) as c:
        resp = c.get("/healthz", headers={"Origin": "http://example.test"})
        assert "access-control-allow-origin" not in resp.headers
    with (
        serve(folder, cors_origins=["http://example.test"]) as s,
        httpx.Client(base_url=s.url) as c,
    ):
        resp = c.options("/rasters/corridor/route", headers=preflight)
        assert resp.headers["access-control-allow-origin"] == "http://example.test"


def test_exposed_bind_without_token_warns(caplog):
    from service.cli import _warn_if_exposed

    with caplog.at_level(logging.WARNING, "costrasterkit"):
        _warn_if_exposed(Settings(host="127.0.0.1"))
        _warn_if_exposed(Settings(host="::1"))
        _warn_if_exposed(Settings(host="0.0.0.0", token=TOKEN))
        assert not caplog.records
        _warn_if_exposed(Settings(host="0.0.0.0"))
    assert "WITHOUT a token" in caplog.text


# -- limits and overload ----------------------------------------------------------------


def test_body_size_limit(folder):
    with serve(folder, max_body_bytes=2048) as s, httpx.Client(base_url=s.url) as c:
        big = {**ROUTE, "pad": "x" * 5000}
        check_error(c.post("/rasters/corridor/route", json=big), 413, "request_too_large", "2048")

        def chunks():
            for _ in range(10):
                yield b" " * 1000

        resp = c.post(
            "/rasters/corridor/route",
            content=chunks(),
            headers={"content-type": "application/json"},
        )
        check_error(resp, 413, "request_too_large")
    # A body under the limit still works after a refusal (new connection).
    with serve(folder, max_body_bytes=2048) as s, httpx.Client(base_url=s.url) as c:
        assert c.post("/rasters/corridor/route", json=ROUTE).status_code == 200


def test_pool_refuses_at_once_when_full():
    import asyncio

    async def scenario():
        pool = WorkerPool(threads=1, queue_limit=1)
        release = threading.Event()
        first = asyncio.ensure_future(pool.run(release.wait, 10))
        second = asyncio.ensure_future(pool.run(release.wait, 10))
        await asyncio.sleep(0.05)
        assert pool.in_flight == 2 and pool.queue_depth == 1
        with pytest.raises(Overloaded) as err:
            await pool.run(release.wait, 10)
        assert err.value.retry_after_s >= 1
        release.set()
        assert await first and await second
        assert pool.in_flight == 0 and pool.rejected == 1
        pool.shutdown()

    asyncio.run(scenario())


def test_abandoned_requests_still_count_until_their_work_ends():
    import asyncio

    async def scenario():
        pool = WorkerPool(threads=1, queue_limit=0, timeout_s=0.05)
        release = threading.Event()
        with pytest.raises(RequestTimeout):
            await pool.run(release.wait, 10)
        # The worker is still busy with the abandoned job: no hidden pile-up.
        with pytest.raises(Overloaded):
            await pool.run(lambda: 1)
        release.set()
        await asyncio.sleep(0.05)
        assert await pool.run(lambda: 7) == 7
        pool.shutdown()

    asyncio.run(scenario())


def test_overload_over_http(folder):
    release = threading.Event()
    with (
        serve(folder, request_threads=1, queue_limit=0) as s,
        httpx.Client(base_url=s.url, timeout=10) as c,
    ):
        busy = s.call_soon(s.app.state.pool.run(release.wait, 30))
        try:
            resp = c.post("/rasters/corridor/route", json=ROUTE)
            check_error(resp, 503, "overloaded", "retry")
            assert resp.headers["retry-after"] == "1"
            assert c.get("/healthz").status_code == 200  # the event loop is free
        finally:
            release.set()
        assert busy.result(timeout=5) is True
        assert c.post("/rasters/corridor/route", json=ROUTE).status_code == 200


def test_timeout_over_http(folder):
    release = threading.Event()
    with (
        serve(folder, request_threads=1, queue_limit=1, request_timeout_s=0.3) as s,
        httpx.Client(base_url=s.url, timeout=10) as c,
    ):
        busy = s.call_soon(s.app.state.pool.run(release.wait, 30))
        try:
            # The only worker is held, so this request waits in the queue past its limit.
            resp = c.post("/rasters/corridor/route", json=ROUTE)
            check_error(resp, 504, "timeout", "0.3 s")
            assert resp.elapsed.total_seconds() < 3
        finally:
            release.set()
        busy.exception(timeout=5)
        assert c.post("/rasters/corridor/route", json=ROUTE).status_code == 200
        assert s.app.state.pool.timed_out >= 1


# -- readiness, reload, bad files --------------------------------------------------------


def test_readyz_and_reload_swap(folder):
    auth = {"Authorization": f"Bearer {TOKEN}"}
    with serve(folder, token=TOKEN) as s, httpx.Client(base_url=s.url, headers=auth) as c:
        ready = c.get("/readyz").json()
        assert ready["status"] == "ready" and ready["rasters"] == ["corridor"]
        assert ready["preprocessing"]["corridor"] in ("off", "pending", "running", "ready")
        write_raster(folder / "second.tif", np.zeros((3, 3), np.uint8))
        resp = c.post("/admin/reload")
        assert resp.status_code == 200 and resp.json()["rasters"] == ["corridor", "second"]
        assert c.get("/rasters/second").status_code == 200
        # A corrupt file: the reload fails, the old rasters keep serving.
        (folder / "second.tif").write_bytes(b"II*\x00garbage")
        check_error(c.post("/admin/reload"), 409, "reload_failed", "second.tif", "still serving")
        assert c.get("/rasters/second").status_code == 200
        assert c.post("/rasters/corridor/route", json=ROUTE).status_code == 200
        last = c.get("/readyz").json()["last_reload"]
        assert last["ok"] is False and "second.tif" in last["detail"]


def test_skip_policy_reports_bad_files(folder):
    (folder / "broken.tif").write_bytes(b"not a tiff")
    write_raster(folder / "twoband.tif", np.zeros((2, 3, 3), np.uint8))
    with serve(folder, on_bad_raster="skip") as s, httpx.Client(base_url=s.url) as c:
        ready = c.get("/readyz").json()
        assert ready["rasters"] == ["corridor"]
        assert set(ready["skipped"]) == {"broken.tif", "twoband.tif"}
        assert "2 bands" in ready["skipped"]["twoband.tif"]
        assert c.get("/rasters/broken").json()["code"] == "raster_not_found"


def test_refuse_policy_fails_startup(folder):
    (folder / "broken.tif").write_bytes(b"not a tiff")
    with pytest.raises(RuntimeError):
        with serve(folder, on_bad_raster="refuse"):
            pass


# -- observability -----------------------------------------------------------------------


def test_request_ids_are_echoed_or_made(folder):
    with serve(folder) as s, httpx.Client(base_url=s.url) as c:
        assert (
            c.get("/healthz", headers={"X-Request-ID": "sim-42"}).headers["x-request-id"]
            == "sim-42"
        )
        made = c.get("/healthz").headers["x-request-id"]
        assert len(made) == 32
        for odd in ("has spaces in it", "x" * 129, "semi;colon"):
            made = c.get("/healthz", headers={"X-Request-ID": odd}).headers["x-request-id"]
            assert made != odd and len(made) == 32


def test_metrics_count_requests_and_show_the_pool(folder):
    with serve(folder) as s, httpx.Client(base_url=s.url) as c:
        c.post("/rasters/corridor/route", json=ROUTE)
        c.get("/rasters/nope")
        text = c.get("/metrics").text
    assert (
        'costrasterkit_requests_total{endpoint="/rasters/{name}/route",method="POST",'
        'status="200"} 1.0'
    ) in text
    assert 'endpoint="/rasters/{name}",method="GET",status="404"' in text
    assert "costrasterkit_request_seconds_bucket" in text
    assert "costrasterkit_pool_queue_depth 0.0" in text
    assert 'costrasterkit_route_cache_hit_ratio{raster="corridor"}' in text
    assert 'costrasterkit_landmarks_ready{raster="corridor"}' in text


def test_access_log_is_one_json_line_per_request(folder, caplog):
    with (
        caplog.at_level(logging.INFO, "costrasterkit.access"),
        serve(folder) as s,
        httpx.Client(base_url=s.url) as c,
    ):
        c.get("/rasters/nope", headers={"X-Request-ID": "abc"})
        c.post("/rasters/corridor/route", json=ROUTE)
    lines = [json.loads(r.getMessage()) for r in caplog.records if r.name == "costrasterkit.access"]
    miss = next(x for x in lines if x["request_id"] == "abc")
    assert miss["status"] == 404 and miss["code"] == "raster_not_found"
    assert miss["latency_ms"] >= 0 and miss["endpoint"] == "/rasters/{name}"
    assert any(x["status"] == 200 and x["method"] == "POST" for x in lines)


def test_search_cell_limit_stops_a_long_search(folder):
    with (
        serve(folder, max_search_cells=5, landmarks=0) as s,
        httpx.Client(base_url=s.url, timeout=30) as c,
    ):
        check_error(
            c.post("/rasters/corridor/route", json=ROUTE),
            422,
            "search_too_large",
            "COSTRASTERKIT_MAX_SEARCH_CELLS",
            "5",
        )
        short = {"start": [0, 5], "destination": [1, 5], "crs": "pixel"}
        assert c.post("/rasters/corridor/route", json=short).status_code == 200
        # The limit binds the time-step walk's search too, and nothing is cached from it.
        step = {**ROUTE, "time_step_s": 60, "max_speed_mps": 4}
        check_error(c.post("/rasters/corridor/resistance", json=step), 422, "search_too_large")
