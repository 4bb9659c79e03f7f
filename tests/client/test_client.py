"""The Python 2.7 / 3.x client against a real uvicorn, under Python 3 and a real 2.7.

The checks themselves live in ``client_checks.py`` so that the very same code runs here
(one test per check) and as a script under ``python2.7`` (and 3.8, if there is one).
"""

from __future__ import annotations

import http.client
import http.server
import json
import os
import shutil
import socket
import socketserver
import struct
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import client_checks
import httpx
import numpy as np
import pytest
from conftest import REPO, Server, _free_port, served_folder

from service.config import Settings

CLIENT = REPO / "client" / "costrasterkit.py"
CHECKS = dict(client_checks.CHECKS)
#: The README's example points on the default raster.
START, DEST = (314575, 6405775), (319575, 6395775)
#: The thesis' listing 6.1 with the raster named ``goteborg`` instead of a file path, the
#: README's points instead of (0, 0) and (47, 11), and the method called on the object
#: made on line 3 (the thesis calls it on the class ``costRaster``, which cannot work).
LISTING_6_1 = """\
from costrasterkit import costRaster

RasterObject = costRaster("goteborg", 90, 12.5)
resistance = RasterObject.timesliceResistance((314575, 6405775), (319575, 6395775), 60, 4)
print resistance
"""


# -- servers that misbehave ----------------------------------------------------------


class Silent:
    """Accepts connections on loopback and never answers."""

    def __init__(self) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}"
        self.held: list[socket.socket] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._accept, daemon=True)

    def _accept(self) -> None:
        while not self.stop.is_set():
            try:
                self.held.append(self.sock.accept()[0])
            except TimeoutError:
                continue

    def __enter__(self) -> Silent:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.thread.join(timeout=5)
        for conn in self.held:
            conn.close()
        self.sock.close()


def _http(
    status: str, body: bytes, content_type: str = "application/json", length: int | None = None
) -> bytes:
    head = (
        f"HTTP/1.1 {status}\r\nContent-Type: {content_type}\r\n"
        f"Content-Length: {len(body) if length is None else length}\r\n"
        "Connection: close\r\n\r\n"
    )
    return head.encode() + body


#: What the canned server sends, by the first segment of the request path.
CANNED = {
    "notjson": _http("200 OK", b"<html><body>a captive portal</body></html>", "text/html"),
    "truncated": _http("200 OK", b'{"status": "ok", "rasters": ["corr', length=400),
    "internal": _http(
        "500 Internal Server Error",
        json.dumps(
            {"detail": "internal error; the server log has details", "code": "internal_error"}
        ).encode(),
    ),
    "htmlerror": _http("502 Bad Gateway", b"<html>502 Bad Gateway</html>", "text/html"),
    "hangup": b"",
    "wrongshape": _http("200 OK", b'{"name": "corridor"}'),
    "badvalue": _http("200 OK", b'{"name": "corridor", "max_cost": 90, "resistance": 1.5}'),
}


class _Canned(socketserver.StreamRequestHandler):
    def handle(self) -> None:
        request_line = self.rfile.readline(65536).decode("latin-1")
        length = 0
        while (line := self.rfile.readline(65536)) not in (b"\r\n", b"\n", b""):
            name, _, value = line.decode("latin-1").partition(":")
            if name.strip().lower() == "content-length":
                length = int(value)
        self.rfile.read(length)  # read the whole request so closing sends no reset
        first = request_line.split(" ")[1].split("/")[1]
        self.wfile.write(CANNED[first])


class Canned(socketserver.ThreadingTCPServer):
    """Raw HTTP answers: not JSON, cut short, an error page, a hang-up, odd fields."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self) -> None:
        super().__init__(("127.0.0.1", 0), _Canned)
        self.url = f"http://127.0.0.1:{self.server_address[1]}"
        self.thread = threading.Thread(target=self.serve_forever, args=(0.05,), daemon=True)

    def __enter__(self) -> Canned:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()
        self.server_close()
        self.thread.join(timeout=5)


class _Flaky(http.server.BaseHTTPRequestHandler):
    """``/<scenario>/<key>/<path>``: the scenario's failure for the key's first requests,
    then ``<path>`` forwarded to the real server; ``GET /count/<key>``: requests seen.

    Scenarios: ``proxy-0`` (forward all), ``503-N-S`` (overloaded, Retry-After S, or none
    if S is ``x``), ``504-N`` (timeout), ``502-N`` (an HTML page), ``422-N`` (a refusal
    with non-ASCII text), ``drop-N-WHERE`` (hang up: ``none`` before the status line,
    ``head`` inside the headers, ``body`` inside the body, ``reset`` with a TCP reset).
    """

    server: Flaky

    def do_GET(self) -> None:
        self._handle()

    def do_POST(self) -> None:
        self._handle()

    def log_message(self, *args) -> None:
        pass

    def _handle(self) -> None:
        body = self.rfile.read(int(self.headers.get("Content-Length") or 0))
        _, scenario, key, *rest = self.path.split("/")
        if scenario == "count":
            return self._send(200, {"count": self.server.counts.get(key, 0)})
        if scenario == "headers":
            return self._send(200, self.server.headers.get(key, {}))
        with self.server.lock:
            seen = self.server.counts[key] = self.server.counts.get(key, 0) + 1
            self.server.headers[key] = {k.lower(): v for k, v in self.headers.items()}
        kind, fails, *args = scenario.split("-")
        if seen > int(fails):
            return self._forward("/" + "/".join(rest), body)
        if kind == "503":
            headers = {} if args[0] == "x" else {"Retry-After": args[0]}
            return self._send(
                503,
                {"detail": "1 requests are already waiting; retry shortly", "code": "overloaded"},
                headers,
            )
        if kind == "504":
            return self._send(
                504,
                {
                    "detail": "the request took longer than 30 s and was abandoned",
                    "code": "timeout",
                },
            )
        if kind == "422":
            return self._send(
                422,
                {"detail": "max_speed_mps för 'göteborg' är för hög", "code": "validation_error"},
            )
        if kind == "502":
            self._raw(_http("502 Bad Gateway", b"<html>502 Bad Gateway</html>", "text/html"))
        elif kind == "drop":
            cut = {
                "none": b"",
                "head": b"HTTP/1.1 200 OK\r\nContent-Type: application/js",
                "body": _http("200 OK", b'{"status": "o', length=300),
            }
            if args[0] == "reset":  # an RST instead of a FIN: ECONNRESET on the client
                self.connection.setsockopt(
                    socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0)
                )
                self.connection.close()
            else:
                self._raw(cut[args[0]])

    def _send(self, status: int, answer: dict, headers: dict | None = None) -> None:
        data = json.dumps(answer).encode()
        self.send_response(status)
        for name, value in {
            "Content-Type": "application/json",
            "Content-Length": str(len(data)),
            **(headers or {}),
        }.items():
            self.send_header(name, value)
        self.end_headers()
        self.wfile.write(data)

    def _raw(self, data: bytes) -> None:
        self.wfile.write(data)
        self.wfile.flush()
        self.close_connection = True

    def _forward(self, path: str, body: bytes) -> None:
        conn = http.client.HTTPConnection("127.0.0.1", self.server.target_port, timeout=60)
        try:
            conn.request(
                self.command,
                path,
                body or None,
                {"Content-Type": self.headers.get("Content-Type", "text/plain")},
            )
            answer = conn.getresponse()
            data = answer.read()
        finally:
            conn.close()
        self.send_response(answer.status)
        self.send_header("Content-Type", answer.getheader("Content-Type", ""))
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)


class Flaky(http.server.ThreadingHTTPServer):
    """A server that fails on purpose, then proxies to the real one, counting requests."""

    daemon_threads = True

    def __init__(self, target_port: int) -> None:
        super().__init__(("127.0.0.1", 0), _Flaky)
        self.target_port = target_port
        self.counts: dict[str, int] = {}
        self.headers: dict[str, dict] = {}  # the last request's headers, by key
        self.lock = threading.Lock()
        self.url = f"http://127.0.0.1:{self.server_address[1]}"
        self.thread = threading.Thread(target=self.serve_forever, args=(0.05,), daemon=True)

    def __enter__(self) -> Flaky:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()
        self.server_close()
        self.thread.join(timeout=5)


@pytest.fixture(scope="module")
def urls(server: Server, tmp_path_factory) -> Iterator[dict]:
    folder = served_folder(tmp_path_factory.mktemp("secured") / "rasters")
    with (
        Silent() as silent,
        Canned() as canned,
        Flaky(server.port) as flaky,
        Server(Settings(rasters=folder, token=client_checks.TOKEN)) as secured,
    ):
        yield {
            "server": server.url,
            "secured": secured.url,
            "silent": silent.url,
            "canned": canned.url,
            "refused": f"http://127.0.0.1:{_free_port()}",
            "flaky": flaky.url,
        }


# -- the other interpreters ------------------------------------------------------------


def _version_of(python: str) -> str | None:
    try:
        out = subprocess.run(
            [python, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
            capture_output=True,
            text=True,
            timeout=20,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def find_python(version: str, env_var: str, pyenv_version: str) -> tuple[str | None, str]:
    """A working ``python<version>``: ``env_var``, PATH, then ``pyenv prefix``; or a reason."""
    given = os.environ.get(env_var)
    if given:
        found = _version_of(given)
        if found != version:
            pytest.fail(f"{env_var}={given} does not run Python {version} (it runs {found})")
        return given, ""
    candidates = [shutil.which(f"python{version}")]
    pyenv = shutil.which("pyenv")
    if pyenv:
        out = subprocess.run(
            [pyenv, "prefix", pyenv_version], capture_output=True, text=True, timeout=20
        )
        if out.returncode == 0 and out.stdout.strip():
            candidates.append(str(Path(out.stdout.strip()) / "bin" / f"python{version}"))
    for candidate in candidates:
        if candidate and _version_of(candidate) == version:
            return candidate, ""
    return None, (
        f"no Python {version} interpreter found (tried ${env_var}, python{version} "
        f"on PATH, `pyenv prefix {pyenv_version}`); install one with "
        f"`pyenv install {pyenv_version}`, or set {env_var} to its python{version}"
    )


@pytest.fixture(scope="session")
def python27() -> str:
    """Python 2.7: required under CI=true, a visible skip elsewhere."""
    python, reason = find_python("2.7", "COSTRASTERKIT_PY27", "2.7.18")
    if python is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true needs Python 2.7 for the client tests: {reason}")
        pytest.skip(reason)
    return python


@pytest.fixture(scope="session")
def python38() -> str:
    """Python 3.8, the oldest 3.x the client supports: optional."""
    python, reason = find_python("3.8", "COSTRASTERKIT_PY38", "3.8.18")
    if python is None:
        pytest.skip(reason)
    return python


def run(python: str, args: list[str], cwd: Path = REPO, **env: str):
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    environ.update(PYTHONDONTWRITEBYTECODE="1", PYTHONIOENCODING="utf-8", **env)
    return subprocess.run(
        [python, *args], cwd=cwd, env=environ, capture_output=True, text=True, timeout=60
    )


def run_checks(python: str, urls: dict) -> None:
    out = run(python, [str(REPO / "tests" / "client" / "client_checks.py"), json.dumps(urls)])
    report = out.stdout + out.stderr
    assert out.returncode == 0, report
    passed = {line.split()[1] for line in out.stdout.splitlines() if line.startswith("ok ")}
    assert passed == set(CHECKS), report


# -- the tests ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_client_check(name: str, urls: dict) -> None:
    CHECKS[name](urls)


def test_client_checks_under_python27(python27: str, urls: dict) -> None:
    run_checks(python27, urls)


def test_client_checks_under_python38(python38: str, urls: dict) -> None:
    run_checks(python38, urls)


def test_py_compile_under_python27(python27: str, tmp_path: Path) -> None:
    shutil.copy(CLIENT, tmp_path)  # py_compile writes the .pyc beside the source
    out = run(python27, ["-m", "py_compile", "costrasterkit.py"], cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "costrasterkit.pyc").is_file()


def test_import_check_catches_a_third_party_import() -> None:
    source = CLIENT.read_text()
    client_checks.assert_stdlib_27_only(source)
    for extra in (
        "import requests",
        "from urllib.request import urlopen",
        "try:\n    import simplejson as json\nexcept ImportError:\n    import json",
    ):
        with pytest.raises(AssertionError, match="not in the Python 2.7 standard library"):
            client_checks.assert_stdlib_27_only(source + "\n" + extra + "\n")


@pytest.mark.parametrize("python", ["python3", "python27"])
def test_thesis_listing_6_1(python: str, request, default_server: Server) -> None:
    """Listing 6.1 as written (the raster named ``goteborg``), the URL from the env."""
    listing = LISTING_6_1
    if python == "python3":
        interpreter = sys.executable
        listing = listing.replace("print resistance", "print(resistance)")
    else:
        interpreter = request.getfixturevalue("python27")
    out = run(
        interpreter, ["-c", listing], cwd=REPO / "client", COSTRASTERKIT_URL=default_server.url
    )
    assert out.returncode == 0, out.stderr
    answer = httpx.post(
        f"{default_server.url}/rasters/goteborg/resistance",
        json={"start": START, "destination": DEST, "time_step_s": 60, "max_speed_mps": 4},
    ).json()
    assert 0 < answer["resistance"] < 1
    assert float(out.stdout) == pytest.approx(answer["resistance"], rel=1e-9)


def test_answers_are_the_services_json(urls: dict) -> None:
    """The client returns the service's answer untouched, NumPy coordinates included."""
    client = client_checks.ck.Client(urls["server"])
    body = {"start": [600005.0, 6699945.0], "destination": [600105.0, 6699975.0]}
    for endpoint, extra in [
        ("resistance", {"time_step_s": 30, "max_speed_mps": 2}),
        ("route", {"max_speed_mps": 2}),
        ("waypoints", {"epsilon_m": 5}),
        ("line", {}),
    ]:
        want = httpx.post(
            f"{urls['server']}/rasters/corridor/{endpoint}", json={**body, **extra}
        ).json()
        start = np.array(body["start"])  # NumPy float64 and int64 as the simulator has them
        dest = np.array(body["destination"], dtype=np.int64)
        got = getattr(client, endpoint)("corridor", start, dest, **extra)
        assert got == want, endpoint
