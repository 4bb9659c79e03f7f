"""FastAPI's own OpenTelemetry, switched by ``COSTRASTERKIT_OPENTELEMETRY``.

Off by default: FastAPI then does not look for providers on each request (a cost of the
time step, see ``service.api.app._telemetry``). On, an operator's usual set-up works:
``FASTAPI_OTEL_AUTO_CONFIGURE=true`` and an OTLP endpoint make a real ``costrasterkit
serve`` export a span per request, here to a plain HTTP receiver on loopback.
"""

from __future__ import annotations

import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx
import pytest

from tests.procs import Served

pytest.importorskip("opentelemetry.sdk.trace", reason="the test extra installs opentelemetry-sdk")
pytest.importorskip("opentelemetry.exporter.otlp.proto.http.trace_exporter")

BODY = {
    "start": [600005.0, 6699995.0],
    "destination": [600035.0, 6699965.0],
    "time_step_s": 1,
    "max_speed_mps": 1,
}


class Receiver:
    """An OTLP/HTTP receiver that only counts what is posted to each path."""

    def __init__(self) -> None:
        posts: dict[str, int] = {}

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802 - http.server's name
                self.rfile.read(int(self.headers.get("content-length", 0)))
                posts[self.path] = posts.get(self.path, 0) + 1
                self.send_response(200)
                self.send_header("content-type", "application/x-protobuf")
                self.send_header("content-length", "0")
                self.end_headers()

            def log_message(self, *args) -> None:
                pass

        self.posts = posts
        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


def _spans_exported(tmp_path, make_raster, enabled: bool) -> int:
    folder = tmp_path / ("on" if enabled else "off")
    folder.mkdir()
    make_raster("flat", [[10] * 4] * 4).rename(folder / "flat.tif")
    receiver = Receiver()
    env = {
        "COSTRASTERKIT_RASTERS": str(folder),
        "COSTRASTERKIT_OPENTELEMETRY": str(enabled).lower(),
        "FASTAPI_OTEL_AUTO_CONFIGURE": "true",
        "OTEL_EXPORTER_OTLP_ENDPOINT": receiver.url,
        "OTEL_EXPORTER_OTLP_PROTOCOL": "http/protobuf",
        "OTEL_METRICS_EXPORTER": "none",
        "OTEL_LOGS_EXPORTER": "none",
        "OTEL_BSP_SCHEDULE_DELAY": "50",  # ms: spans leave in batches this often
    }
    try:
        with Served(env=env) as served:
            served.wait_up(path="/readyz")
            for _ in range(3):
                got = httpx.post(f"{served.url}/rasters/flat/resistance", json=BODY, timeout=30)
                assert got.status_code == 200, got.text
            deadline = time.monotonic() + 10
            while enabled and not receiver.posts and time.monotonic() < deadline:
                time.sleep(0.05)
            if not enabled:
                time.sleep(0.5)  # ten export periods: nothing may come
        return receiver.posts.get("/v1/traces", 0)
    finally:
        receiver.close()


def test_no_spans_by_default_and_spans_when_switched_on(tmp_path, make_raster):
    assert _spans_exported(tmp_path, make_raster, enabled=False) == 0
    assert _spans_exported(tmp_path, make_raster, enabled=True) >= 1
