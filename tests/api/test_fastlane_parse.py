"""The fast lane validates the raw bytes in one call (``model_validate_json``); the route
it stands in for parses with ``json.loads`` and validates the object (FastAPI's way).

Wherever the one-call parse accepts a body, the route's must accept it too and give the
same request, field for field and bit for bit (where it refuses, the fast lane hands the
body to the route, which answers as always). Bodies are drawn where parsers differ:
float spellings (exponents, long mantissas, halfway cases, -0), integers past 2**53,
strings given for numbers and booleans, escapes, duplicate keys, NaN and Infinity,
whitespace, trailing bytes and broken UTF-8.
"""

from __future__ import annotations

import json
import math

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from service.api.schemas.resistance import ResistanceRequest

FLOAT_TEXT = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.floats(-1e7, 1e7).map(lambda v: f"{v:.17e}"),
    st.integers(-(2**70), 2**70).map(str),
    st.tuples(st.integers(0, 10**25), st.integers(0, 10**25), st.integers(-330, 310)).map(
        lambda t: f"{t[0]}.{t[1]}e{t[2]}"
    ),
    st.sampled_from(
        [
            "612345.5",
            "6920000",
            "-0",
            "-0.0",
            "0e0",
            "1E400",
            "NaN",
            "Infinity",
            "-Infinity",
            '"60"',
            '"6e1"',
            '" 60 "',
            "true",
            "null",
            "9007199254740993",
            "2.2250738585072011e-308",
            "0.1000000000000000055511151231257827",
            "1.00000000000000011102230246251565404236316680908203125",
            "01",
            "1.",
            ".5",
            "+1",
        ]
    ),
)


def spelled(lo: float, hi: float):
    """A number in ``[lo, hi]`` spelled as JSON may spell it, or now and then anything."""
    value = st.floats(lo, hi)
    return st.one_of(
        value.map(repr),
        value.map(lambda v: f"{v:.17e}"),
        value.map(lambda v: f"{v:.25f}"),
        value.map(lambda v: f"{v:.3g}"),
        st.integers(int(math.ceil(lo)), int(hi)).map(str),
        value.map(lambda v: f'"{v!r}"'),
        FLOAT_TEXT,
    )


COORDINATE = spelled(-1e7, 1e7)
BOOL_TEXT = st.sampled_from(["true", "false", '"true"', '"false"', "1", "0", '"yes"', "null"])
CRS_TEXT = st.sampled_from(
    ["null", '"EPSG:3006"', '"epsg:3006"', '" pixel "', '"\\u0070ixel"', '"\\ud800"', '"x"']
)


@st.composite
def raw_bodies(draw) -> bytes:
    fields = {
        "start": f"[{draw(COORDINATE)}, {draw(COORDINATE)}]",
        "destination": f"[{draw(COORDINATE)},{draw(COORDINATE)}]",
        "time_step_s": draw(spelled(1e-9, 1e6)),
        "max_speed_mps": draw(spelled(0.001, 1000.0)),
    }
    optional = {
        "crs": CRS_TEXT,
        "corner_cutting": BOOL_TEXT,
        "slope_distance": BOOL_TEXT,
        "snap": BOOL_TEXT,
        "neighbours": st.sampled_from(["8", "16", "8.0", '"16"', "9"]),
        "path": st.sampled_from(['"straight"', '"least_cost"', '"STRAIGHT"', '"str\\u0061ight"']),
        "snap_max_m": spelled(0, 1e4),
        "then": st.sampled_from(["[]", "[[1, 2]]", "[[1e3, 2], [3, 4.5]]", "{}"]),
        "scenario": st.sampled_from(["null", '"a"', '"A"', '""']),
    }
    for key, values in optional.items():
        if draw(st.integers(0, 3)) == 0:
            fields[key] = draw(values)
    items = [f'"{k}": {v}' for k, v in fields.items()]
    if draw(st.integers(0, 5)) == 0:  # a duplicate key: the last one counts
        key = draw(st.sampled_from(sorted(fields)))
        items.append(f'"{key}": {fields[key] if key not in ("start", "destination") else "[1, 2]"}')
    text = "{" + draw(st.sampled_from([", ", ",", " ,\n\t"])).join(items) + "}"
    text = draw(st.sampled_from(["", " ", "\n"])) + text + draw(st.sampled_from(["", " ", "x"]))
    raw = text.encode()
    if draw(st.integers(0, 20)) == 0:
        raw = raw.replace(b"start", b"st\xffart")
    return raw


def route_parse(raw: bytes):
    try:
        return ResistanceRequest.model_validate(json.loads(raw))
    except (ValueError, RecursionError, ValidationError):
        return None


def fast_parse(raw: bytes):
    try:
        return ResistanceRequest.model_validate_json(raw)
    except (ValueError, RecursionError, ValidationError):
        return None


def bits(value):
    """A field value with every float as its exact bits (so -0.0 and 0.0 differ)."""
    if isinstance(value, float):
        return ("float", value.hex()) if not math.isnan(value) else ("float", "nan")
    if isinstance(value, list | tuple):
        return [bits(v) for v in value]
    return (type(value).__name__, value)


@settings(max_examples=3000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw_bodies())
def test_what_the_fast_parse_accepts_the_route_reads_the_same(raw):
    fast, route = fast_parse(raw), route_parse(raw)
    event(
        "both accept"
        if fast and route
        else "route only"
        if route
        else "fast only"
        if fast
        else "neither"
    )
    if fast is None:
        return  # the route answers, as it always did
    assert route is not None, raw
    for name in ResistanceRequest.model_fields:
        assert bits(getattr(fast, name)) == bits(getattr(route, name)), (name, raw)
