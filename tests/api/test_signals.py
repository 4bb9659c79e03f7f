"""Signals on a real ``costrasterkit serve`` process: SIGHUP reloads, SIGTERM is graceful."""

from __future__ import annotations

import json
import signal
import socket
import time

import httpx
import numpy as np

from tests.cli.test_cli import env, free_port, good_folder, serving, wait_healthy
from tests.conftest import write_raster


def test_sighup_reloads_the_folder(tmp_path):
    folder = good_folder(tmp_path / "rasters")
    port, log = free_port(), tmp_path / "serve.log"
    with serving(["--rasters", str(folder), "--port", str(port)], env(), log) as proc:
        wait_healthy(proc, port, log)
        write_raster(folder / "gamma.tif", np.zeros((4, 4), np.uint8))
        proc.send_signal(signal.SIGHUP)
        deadline = time.monotonic() + 20
        names = []
        while time.monotonic() < deadline and "gamma" not in names:
            time.sleep(0.1)
            names = httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=5).json()["rasters"]
        assert names == ["alpha", "beta-2", "gamma"], log.read_text()
        # A corrupt replacement: SIGHUP fails the reload, the old set keeps serving.
        (folder / "gamma.tif").write_bytes(b"II*\x00truncated")
        proc.send_signal(signal.SIGHUP)
        time.sleep(1.0)
        assert httpx.get(f"http://127.0.0.1:{port}/rasters/gamma", timeout=5).status_code == 200
    assert "reload failed" in log.read_text()


def test_sigterm_lets_the_request_in_flight_finish(tmp_path):
    folder = good_folder(tmp_path / "rasters")
    port, log = free_port(), tmp_path / "serve.log"
    body = json.dumps({"start": [0, 5], "destination": [11, 5], "crs": "pixel"}).encode()
    with serving(["--rasters", str(folder), "--port", str(port)], env(), log) as proc:
        wait_healthy(proc, port, log)
        sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        sock.sendall(
            b"POST /rasters/alpha/route HTTP/1.1\r\nHost: t\r\n"
            b"Content-Type: application/json\r\n"
            b"Content-Length: " + str(len(body)).encode() + b"\r\n\r\n" + body[:10]
        )
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)  # mid-request: the body is half sent
        time.sleep(0.5)
        # New connections are refused while the old one is finishing.
        try:
            socket.create_connection(("127.0.0.1", port), timeout=2).close()
            refused = False
        except OSError:
            refused = True
        sock.sendall(body[10:])
        answer = b""
        while b"\r\n\r\n" not in answer or not answer.rstrip().endswith(b"}"):
            chunk = sock.recv(65536)
            if not chunk:
                break
            answer += chunk
        sock.close()
        assert answer.startswith(b"HTTP/1.1 200"), answer[:200]
        assert b'"cost_m"' in answer
        assert refused
        proc.wait(timeout=15)
    assert proc.returncode in (0, -signal.SIGTERM)
