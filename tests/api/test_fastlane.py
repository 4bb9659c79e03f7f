"""The fast lane (``service/api/fastlane.py``) against the route it stands in for.

Two real uvicorns serve the same rasters, one with the fast lane and one without
(``fast_lane=False``: every request takes the FastAPI route). Every request, valid or
not, must get the same status and the same bytes from both; the fast lane must really
answer the common time step (its answers are counted); and what the service records
about a request (metrics, access log) must not tell the two lanes apart.
"""

from __future__ import annotations

import json
import logging
import time

import httpx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.api.fastlane import ResistanceFastLane
from service.api.middleware import access_line, new_request_id
from service.config import Settings
from service.engine.slope import king_step_lengths, step_lengths
from tests.conftest import ORIGIN, Server, served_folder

NAMES = ["corridor", "walled", "diagonal", "oblong", "tagged", "nope"]


@pytest.fixture(scope="module")
def lanes(tmp_path_factory):
    """``(fast, plain)``: the same folder served with and without the fast lane."""
    folder = served_folder(tmp_path_factory.mktemp("lanes") / "rasters")
    with (
        Server(Settings(rasters=folder, fast_lane=True)) as fast,
        Server(Settings(rasters=folder, fast_lane=False)) as plain,
    ):
        yield fast, plain


def fast_lane_of(server: Server) -> ResistanceFastLane | None:
    layer = server.app.middleware_stack
    while not isinstance(layer, ResistanceFastLane):
        layer = getattr(layer, "app", None)
        if layer is None:
            return None
    return layer


def answers(server: Server, name: str, content: bytes, query: str = "", **headers):
    response = httpx.post(
        f"{server.url}/rasters/{name}/resistance{query}",
        content=content,
        headers={"content-type": "application/json", **headers},
        timeout=60,
    )
    kept = {k: response.headers.get(k) for k in ("content-type", "content-length")}
    return response.status_code, kept, response.content


def same_from_both(lanes, name, content, query="", **headers):
    """Ask the plain server once and the fast one twice (the first may fill its cache)."""
    fast, plain = lanes
    expected = answers(plain, name, content, query, **headers)
    for _ in range(2):
        assert answers(fast, name, content, query, **headers) == expected
    return expected


def point(draw, crs):
    if crs == "pixel":
        return [draw(st.integers(-2, 14)), draw(st.integers(-2, 12))]
    if crs == "EPSG:4326":
        return [draw(st.floats(15.0, 15.1)), draw(st.floats(60.4, 60.5))]
    return [
        ORIGIN[0] + draw(st.floats(-15, 135)),
        ORIGIN[1] - draw(st.floats(-15, 115)),
    ]


@st.composite
def bodies(draw):
    crs = draw(st.sampled_from([None, None, None, "EPSG:3006", "epsg:3006", "pixel"]))
    body = {"start": point(draw, crs), "destination": point(draw, crs)}
    if crs is not None or draw(st.booleans()):
        body["crs"] = crs
    body["time_step_s"] = draw(st.sampled_from([0.001, 1, 5.5, 60, 1e6, 0, "60", -1]))
    body["max_speed_mps"] = draw(st.sampled_from([0.5, 4, 4.0, 1000, 0, "fast"]))
    for key, values in (
        ("path", ["least_cost", "straight", "STRAIGHT"]),
        ("corner_cutting", [False, True, "true", 1]),
        ("neighbours", [8, 16, 9, "16"]),
        ("slope_distance", [False, True]),
        ("then", [[], [body["destination"]], [body["start"], body["destination"]]]),
        ("extra", [1]),
    ):
        if draw(st.integers(0, 3)) == 0:
            body[key] = draw(st.sampled_from(values))
    return body


@settings(
    max_examples=150,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(name=st.sampled_from(NAMES), body=bodies())
def test_every_body_gets_the_same_bytes_from_both_lanes(lanes, name, body):
    same_from_both(lanes, name, json.dumps(body).encode())


@pytest.mark.parametrize(
    ("content", "query", "headers"),
    [
        (b"{", "", {}),
        (b"", "", {}),
        (b"[]", "", {}),
        (b"null", "", {}),
        (b"\xef\xbb\xbf{}", "", {}),
        (b'{"start": NaN}', "", {}),
        (b"[" * 100_000, "", {}),
        (None, "?x=1", {}),
        (None, "", {"content-type": "text/plain"}),
        (None, "", {"content-type": "application/json; charset=utf-8"}),
        (None, "", {"content-type": "APPLICATION/JSON"}),
    ],
)
def test_odd_requests_get_the_same_bytes_from_both_lanes(lanes, content, query, headers):
    body = {"start": [600_005, 6_699_945], "destination": [600_115, 6_699_945]}
    good = json.dumps({**body, "time_step_s": 5, "max_speed_mps": 4}).encode()
    same_from_both(lanes, "corridor", good if content is None else content, query, **headers)


def walk(server: Server, steps: int, tag: str = "") -> list[bytes]:
    """``steps`` time steps of one unit; with ``tag``, request ids ``tag`` + 8 hex digits."""
    body = {
        "start": [600_005, 6_699_945],
        "destination": [600_115, 6_699_945],
        "time_step_s": 4,
        "max_speed_mps": 4,
    }
    out = []
    with httpx.Client(base_url=server.url) as client:
        for i in range(steps):
            headers = {"x-request-id": f"{tag}{i:08x}"} if tag else {}
            r = client.post("/rasters/corridor/resistance", json=body, headers=headers)
            assert r.status_code == 200, r.text
            out.append(r.content)
            body["start"] = r.json()["position"]
    return out


def test_the_fast_lane_answers_a_walking_unit_as_the_route_does(lanes):
    fast, plain = lanes
    before = fast_lane_of(fast).answered
    assert walk(fast, 6) == walk(plain, 6)
    assert fast_lane_of(fast).answered - before >= 5  # every step after the first search
    assert fast_lane_of(plain) is None


def test_fast_lane_answers_are_counted_and_logged_as_the_routes(lanes, caplog):
    fast, plain = lanes

    fast_tag, plain_tag = "f" * 24, "0" * 24  # 32 characters, as generated ids are

    def logged():
        # only this test's requests: a line of an earlier test may still be on its way
        return [
            r
            for r in caplog.records
            if r.name == "costrasterkit.access"
            and json.loads(r.getMessage())["request_id"][:24] in (fast_tag, plain_tag)
        ]

    with caplog.at_level(logging.INFO, "costrasterkit.access"):
        walk(fast, 3, fast_tag)
        walk(plain, 3, plain_tag)
        # The server logs a request after its answer has left: wait for the last lines.
        deadline = time.monotonic() + 5
        while len(logged()) < 6 and time.monotonic() < deadline:
            time.sleep(0.01)
    lines = sorted((json.loads(r.getMessage()) for r in logged()), key=lambda x: x["request_id"])
    for line in lines:
        assert len(line.pop("request_id")) == 32 and line.pop("latency_ms") >= 0
    # sorted by id: the plain lane's three, then the fast lane's
    assert len(lines) == 6 and lines[:3] == lines[3:]
    assert lines[0]["endpoint"] == "/rasters/{name}/resistance"
    for server in lanes:
        text = httpx.get(f"{server.url}/metrics").text
        assert (
            'costrasterkit_requests_total{endpoint="/rasters/{name}/resistance",method="POST",'
            'status="200"}'
        ) in text


def test_request_ids_are_version_4_uuids():
    import uuid

    for _ in range(200):
        made = uuid.UUID(hex=new_request_id())
        assert made.version == 4 and made.variant == uuid.RFC_4122


@settings(max_examples=300, deadline=None)
@given(
    steps=st.lists(st.tuples(st.integers(-2, 2), st.integers(-2, 2)), max_size=30),
    sampling=st.tuples(st.sampled_from([1.0, 10.0, 0.3, 25.0]), st.floats(0.01, 100.0)),
)
def test_king_step_lengths_equal_step_lengths_bit_for_bit(steps, sampling):
    cells = np.cumsum(np.array([(50, 50), *steps], dtype=np.int64), axis=0)
    fast = king_step_lengths(cells, sampling)
    if any(max(abs(dr), abs(dc)) > 1 for dr, dc in steps):
        assert fast is None
    else:
        assert fast.tobytes() == step_lengths(cells, sampling).tobytes()


@settings(max_examples=300, deadline=None)
@given(
    text=st.lists(st.text(), min_size=5, max_size=5),
    status=st.integers(100, 599),
    code=st.none() | st.text(),
    latency_ms=st.floats(0, 1e7, allow_nan=False),
)
def test_the_access_line_is_what_json_dumps_writes(text, status, code, latency_ms):
    request_id, method, path, endpoint, client = text
    latency_ms = round(latency_ms, 3)
    fields = (request_id, method, path, endpoint, status, code, latency_ms, client)
    keys = ("request_id", "method", "path", "endpoint", "status", "code", "latency_ms", "client")
    expected = json.dumps(dict(zip(keys, fields)), separators=(",", ":"))
    assert access_line(*fields) == expected
