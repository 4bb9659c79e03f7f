"""Rasters in S3-compatible object storage, served from a real S3 server on loopback.

moto's server mode (``moto[server]``, a test dependency) plays S3; a small counting
proxy in front of it records every byte the service fetches. The service lists the
folder itself (SigV4, standard library) and reads the files through GDAL's ``/vsis3/``:
a small raster whole, once; a large tiled one window by window, so a short route
fetches a few tiles, not the file. Skipped when moto is missing, except under CI.
"""

from __future__ import annotations

import http.client
import os
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import httpx
import numpy as np
import pytest
import rasterio
from affine import Affine

from service.config import Settings
from service.errors import RasterLoadError
from service.raster import objectstore
from service.raster.registry import Registry
from tests.conftest import ORIGIN, Server, _free_port, corridor, write_raster

try:
    import boto3
    from moto.server import ThreadedMotoServer
except ImportError:  # pragma: no cover - depends on the environment
    if os.environ.get("CI", "").lower() == "true":
        raise
    pytest.skip("moto[server] is not installed (pip install -e '.[test]')", allow_module_level=True)

BUCKET = "terrain"
BIG = 2048  # cells a side of the large raster: 4 Mi cells, 16 x 16 tiles of 256
#: What the large route needs: a few tiles of the 256 (plus GDAL's header reads).
ROUTE_BIG = {
    "start": [ORIGIN[0] + 10_005, ORIGIN[1] - 10_005],
    "destination": [ORIGIN[0] + 11_505, ORIGIN[1] - 10_805],
}


class Counting(BaseHTTPRequestHandler):
    """Forwards every request to moto and records (method, path, range, bytes back)."""

    protocol_version = "HTTP/1.1"
    upstream: tuple[str, int]
    log: list
    lock = threading.Lock()

    def _forward(self) -> None:
        length = int(self.headers.get("content-length") or 0)
        body = self.rfile.read(length) if length else None
        conn = http.client.HTTPConnection(*self.upstream, timeout=30)
        conn.request(self.command, self.path, body, dict(self.headers.items()))
        answer = conn.getresponse()
        data = answer.read()
        with self.lock:
            self.log.append((self.command, self.path, self.headers.get("range"), len(data)))
        self.send_response(answer.status)
        for key, value in answer.getheaders():
            if key.lower() not in ("transfer-encoding", "connection", "content-length"):
                self.send_header(key, value)
        self.send_header("content-length", str(len(data)))
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(data)
        conn.close()

    do_GET = do_HEAD = do_PUT = do_POST = do_DELETE = _forward

    def log_message(self, *args) -> None:
        pass


@pytest.fixture(scope="module")
def s3(tmp_path_factory):
    """``(endpoint url through the proxy, request log)`` with the bucket filled."""
    moto = ThreadedMotoServer(ip_address="127.0.0.1", port=_free_port(), verbose=False)
    moto.start()
    log: list = []
    handler = type("Handler", (Counting,), {"upstream": moto._server.server_address, "log": log})
    proxy = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=proxy.serve_forever, daemon=True).start()
    host, port = moto._server.server_address[:2]
    client = boto3.client(
        "s3",
        endpoint_url=f"http://{host}:{port}",
        aws_access_key_id="testing",
        aws_secret_access_key="testing",
        region_name="us-east-1",
    )
    client.create_bucket(Bucket=BUCKET)
    folder = tmp_path_factory.mktemp("s3")
    small = write_raster(folder / "corridor.tif", corridor())
    big = folder / "big.tif"
    rng = np.random.default_rng(7)
    values = rng.integers(0, 40, size=(BIG, BIG), dtype=np.uint8)
    profile = {
        "driver": "GTiff",
        "width": BIG,
        "height": BIG,
        "count": 1,
        "dtype": "uint8",
        "crs": "EPSG:3006",
        "transform": Affine(10.0, 0, ORIGIN[0], 0, -10.0, ORIGIN[1]),
        "tiled": True,
        "blockxsize": 256,
        "blockysize": 256,
        "compress": "deflate",
    }
    with rasterio.open(big, "w", **profile) as dst:
        dst.write(values, 1)
    for prefix in ("rasters", "served"):  # served/: not yet in GDAL's cache when served
        for path in (small, big):
            client.upload_file(str(path), BUCKET, f"{prefix}/{path.name}")
    client.put_object(Bucket=BUCKET, Key="rasters/notes.txt", Body=b"not a raster")
    client.put_object(Bucket=BUCKET, Key="rasters/deeper/other.tif", Body=b"not listed")
    sizes = {"corridor": small.stat().st_size, "big": big.stat().st_size}
    yield f"http://127.0.0.1:{proxy.server_address[1]}", log, sizes
    proxy.shutdown()
    moto.stop()


@pytest.fixture
def aws_env(s3, monkeypatch):
    url, log, sizes = s3
    for key, value in {
        "AWS_ACCESS_KEY_ID": "testing",
        "AWS_SECRET_ACCESS_KEY": "testing",
        "AWS_REGION": "us-east-1",
        "AWS_ENDPOINT_URL": url,
        "AWS_VIRTUAL_HOSTING": "FALSE",
        # set here so that what configure_gdal() derives is undone after the test
        "AWS_S3_ENDPOINT": "",
        "AWS_HTTPS": "",
        "GDAL_DISABLE_READDIR_ON_OPEN": "",
    }.items():
        monkeypatch.setenv(key, value)
    for key in ("AWS_S3_ENDPOINT", "AWS_HTTPS", "GDAL_DISABLE_READDIR_ON_OPEN"):
        monkeypatch.delenv(key)
    return log, sizes


def fetched(log, since: int) -> int:
    return sum(n for method, path, _, n in log[since:] if method == "GET" and ".tif" in path)


def test_locations_are_read_from_urls_and_from_paths():
    assert objectstore.s3_location("s3://bucket/some/prefix/") == ("bucket", "some/prefix/")
    assert objectstore.s3_location(Path("s3://bucket/p")) == ("bucket", "p/")
    assert objectstore.s3_location("s3://bucket") == ("bucket", "")
    assert objectstore.s3_location("rasters/") is None


def test_endpoint_url_configures_gdal(aws_env):
    objectstore.configure_gdal()
    assert os.environ["AWS_S3_ENDPOINT"].startswith("127.0.0.1:")
    assert os.environ["AWS_HTTPS"] == "NO"


def test_the_folder_is_listed_and_each_raster_read_as_its_size_asks(aws_env):
    registry = Registry.from_location(
        f"s3://{BUCKET}/rasters", Settings(lazy_min_cells=1_000_000).load_options()
    )
    assert registry.names() == ["big", "corridor"]
    assert registry.get("corridor").storage == "memory"
    assert registry.get("big").storage == "lazy"


def test_a_bad_listing_says_what_went_wrong(aws_env, monkeypatch):
    with pytest.raises(RasterLoadError, match="holds no"):
        Registry.from_location(f"s3://{BUCKET}/nothing-here", Settings().load_options())
    with pytest.raises(RasterLoadError, match="HTTP 404"):
        Registry.from_location("s3://no-such-bucket/rasters", Settings().load_options())
    monkeypatch.delenv("AWS_SECRET_ACCESS_KEY")
    with pytest.raises(RasterLoadError, match="AWS_SECRET_ACCESS_KEY"):
        Registry.from_location(f"s3://{BUCKET}/rasters", Settings().load_options())


def test_served_from_object_storage_fetching_only_what_routes_need(aws_env, capsys):
    log, sizes = aws_env
    settings = Settings(
        rasters=Path(f"s3://{BUCKET}/served"), lazy_min_cells=1_000_000, landmarks=0
    )
    since = len(log)
    with Server(settings) as server, httpx.Client(base_url=server.url, timeout=60) as c:
        loaded = fetched(log, since)
        assert {r["name"] for r in c.get("/rasters").json()} == {"big", "corridor"}
        per_route = {}
        for name, body in (
            ("corridor", {"start": [600_005, 6_699_945], "destination": [600_115, 6_699_945]}),
            ("big", ROUTE_BIG),
        ):
            for run in ("first", "again"):
                before = len(log)
                r = c.post(f"/rasters/{name}/route", json=body)
                assert r.status_code == 200, r.text
                per_route[name, run] = (fetched(log, before), len(log) - before)
    with capsys.disabled():
        print(
            f"\nobject storage: start-up fetched {loaded:,} bytes (files: corridor "
            f"{sizes['corridor']:,}, big {sizes['big']:,} bytes, {BIG}x{BIG} cells); per "
            "route, bytes (requests): "
            + ", ".join(f"{n} {run} {b:,} ({k})" for (n, run), (b, k) in per_route.items())
        )
    assert sizes["corridor"] <= loaded < sizes["big"] / 8  # the small one whole, once
    assert per_route["corridor", "first"][0] == 0
    assert 0 < per_route["big", "first"][0] < sizes["big"] / 8  # a few tiles of 256
