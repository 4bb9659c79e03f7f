# -*- coding: utf-8 -*-
"""costrasterkit.py: the one-file client of the costrasterkit terrain-mobility service.

SANDIS II (Python 2.7.5) and any Python 3.8+ program use it to ask the service how much
the terrain slows a unit during one time step, and for a least-cost route as way points.
Standard library only; the work happens in the service, this file only talks HTTP.

Install: copy this file next to the simulator's source (the folder of the module that
imports it). Start the service (``make serve`` in the costrasterkit folder, or
``costrasterkit serve``); it listens on http://127.0.0.1:8000. Elsewhere, pass ``url=``
or set the environment variable ``COSTRASTERKIT_URL``.

Example (the thesis' listing 6.1, then one time step's speed and the way points)::

    from costrasterkit import costRaster
    terrain = costRaster("goteborg", 90, 12.5)      # raster name, its max cost, RDP epsilon (m)
    r = terrain.timesliceResistance((314575, 6405775), (319575, 6395775), 60, 4)
    speed = top_speed * (1 - r)                     # this time step's speed
    legs = terrain.shortest_path_waypoints((314575, 6405775), (319575, 6395775))
    rs = terrain.timeslicesResistance([(a, b, 60, 4), (c, d, 60, 2)])  # many units at once

How SANDIS applies ``resistance``: every time step, for every moving unit, ask
``timesliceResistance(position, next_way_point, time_step_s, top_speed)`` and move the
unit at ``top_speed * (1 - resistance)`` for that step (multiply the unit's speed on open
ground, not the previous step's reduced speed). Ask again each step from the new
position, and when a way point is reached ask towards the next one. ``resistance`` is in
[0, 1]: 0 on a road, 1 if the unit cannot move at all (it starts in NO-GO).

Points are map coordinates ``(x, y)`` in the raster's CRS; ``coordinates="pixel"`` (on
the constructor or per call) takes ``(col, row)`` and gives way points as ``(col, row)``.

``Client(url=None, timeout=None, retries=0, backoff_s=0.5, max_wait_s=30, token=None)``
is the plain API for new code: one method per endpoint, returning the service's JSON as dicts and
lists (see its docstring).

Arguments are checked before anything is sent: ``TypeError`` for a wrong type or shape
(a point that is not a pair of numbers, ``True`` where a number belongs), ``ValueError``
for a value out of range (a negative speed, NaN). The service's own limits (speed at most
1000 m/s, ``neighbours`` 8 or 16, ...) come back as ``InvalidRequest``.

Every call has a timeout (``DEFAULT_TIMEOUT_S`` seconds unless told otherwise, for the
connection and for each read). Errors are raised, never replaced by a default value::

    CostRasterError                  anything this module raises about the service (.url)
    +-- ServiceUnavailable           transient: worth trying again later (.retry_after)
    |   +-- ServiceTimeout           no answer within the timeout
    |   +-- ConnectionDropped        the connection broke mid-answer (.status if known)
    |   +-- ServiceBusy (APIError)   HTTP 502, 503 overloaded, 504 timeout (.status,
    |                                .code, .detail; .code None without the service's body)
    +-- BadResponse                  an answer that is not the service's JSON (.status)
    +-- MaxCostMismatch (ValueError) costRaster's maxCost differs from the service's
    +-- APIError                     the service refused: .status, .code, .detail;
        |                            raised as is for other codes (internal_error, ...)
        +-- RasterNotFound      (LookupError)  raster_not_found
        +-- PointOutsideRaster  (ValueError)   point_outside_raster
        +-- EndpointNoGo        (ValueError)   endpoint_no_go
        +-- NoRoute             (ValueError)   no_route
        +-- InvalidRequest      (ValueError)   validation_error
        +-- RequestTooLarge     (ValueError)   request_too_large, search_too_large, ...
        +-- NoElevation         (ValueError)   no_elevation
        +-- InvalidObjective    (ValueError)   invalid_objective, unknown_layer, no_layers

``ServiceUnavailable`` covers everything transient: connection refused or reset, a
server that dies mid-answer, 502/503/504, timeouts. Its ``retry_after`` is the seconds of
the answer's ``Retry-After`` header, else None. With ``retries=N`` the client itself tries
a transient failure up to N more times (never a 4xx or another refusal), waiting
``backoff_s``, then twice that, ... or the server's ``Retry-After`` if longer, at most
``max_wait_s``; a ``Retry-After`` beyond ``max_wait_s`` is raised at once. If the service
stays down, the error names the URL and how to start the service; the simulator decides
what to do (pause the scenario, or run that step without terrain), the client never
guesses.

Text on Python 2.7: ``str(error)`` is UTF-8 bytes and ``unicode(error)`` the text, so
an error formats into both ``str`` and ``unicode`` strings and ``logging``; ``.code`` is
a native ``str``; every text the client hands back (``.detail``, the JSON answers) is
``str`` when ASCII, else ``unicode``.
"""

import errno
import json
import math
import numbers
import os
import re
import socket
import sys
import time
from email.utils import mktime_tz, parsedate_tz

try:  # Python 3
    from http.client import HTTPException
    from urllib.error import HTTPError, URLError
    from urllib.parse import quote, urlsplit
    from urllib.request import ProxyHandler, Request, build_opener
except ImportError:  # Python 2.7
    from httplib import HTTPException
    from urllib import quote
    from urllib2 import HTTPError, ProxyHandler, Request, URLError, build_opener
    from urlparse import urlsplit

PY2 = sys.version_info[0] == 2
_UNICODE = type(u"")
_TEXT = (str, _UNICODE)  # str and unicode on Python 2

__version__ = "0.2.0"
__all__ = [
    "APIError", "BadResponse", "Client", "ConnectionDropped", "CostRasterError",
    "DEFAULT_TIMEOUT_S", "DEFAULT_URL", "EndpointNoGo", "InvalidRequest", "MaxCostMismatch",
    "NoElevation", "NoRoute", "PointOutsideRaster", "RasterNotFound", "RequestTooLarge",
    "ServiceBusy", "ServiceTimeout", "ServiceUnavailable", "THESIS_SNAP_MAX_M", "costRaster",
]

DEFAULT_URL = "http://127.0.0.1:8000"
DEFAULT_TIMEOUT_S = 5.0
URL_ENV = "COSTRASTERKIT_URL"
TOKEN_ENV = "COSTRASTERKIT_TOKEN"
#: Sent with every time step: deploy/nginx/costrasterkit.conf sends the steps toward one
#: way point to the replica that holds that destination's search tree.
ROUTE_KEY_HEADER = "X-Costrasterkit-Route-Key"
START_HINT = ("start it with `make serve` in the costrasterkit folder (or `costrasterkit "
              "serve --rasters DIR --port PORT`), or point the client at a running one "
              "with url=... or the environment variable " + URL_ENV)
_LOOPBACK = ("127.0.0.1", "localhost", "::1")
_REFUSED = (errno.ECONNREFUSED, 10061)  # 10061: WSAECONNREFUSED on Windows
#: The connection was made, then lost (10053/10054: their Windows codes).
_DROPPED = (errno.ECONNRESET, errno.ECONNABORTED, errno.EPIPE, 10053, 10054)
#: Statuses of a service that is there but cannot answer now (or a gateway before it).
_BUSY = (502, 503, 504)


def _text(value):
    """A message part as text (``unicode`` on Python 2; UTF-8 or Latin-1 bytes decoded)."""
    if isinstance(value, _UNICODE):
        return value
    if isinstance(value, bytes):
        try:
            return value.decode("utf-8")
        except UnicodeDecodeError:
            return value.decode("latin-1")
    return _text(str(value))


def _native(text):
    """A message Python 2 can print (UTF-8 ``str``, not unicode); unchanged on Python 3."""
    if PY2 and isinstance(text, _UNICODE):
        return text.encode("utf-8")
    return text


def _tidy(text):
    """Text to hand back: on Python 2 a ``str`` if it is ASCII (it then mixes with any
    ``str`` and ``unicode``), else ``unicode``; unchanged on Python 3."""
    if PY2 and isinstance(text, _UNICODE):
        try:
            return text.encode("ascii")
        except UnicodeEncodeError:
            return text
    return text


def _tidy_json(value):
    """A decoded JSON answer with every string :func:`_tidy` (Python 2 only)."""
    if isinstance(value, dict):
        return dict((_tidy(k), _tidy_json(v)) for k, v in value.items())
    if isinstance(value, list):
        return [_tidy_json(v) for v in value]
    return _tidy(value)


# -- errors ---------------------------------------------------------------------------


class CostRasterError(Exception):
    """Root of every error this module raises about the service; ``.url`` it concerns."""

    def __init__(self, message, url=None):
        self._message = _text(message)
        Exception.__init__(self, _native(self._message))
        self.url = None if url is None else _tidy(_text(url))

    def __str__(self):
        return _native(self._message)

    def __unicode__(self):  # Python 2's unicode(error), and u"%s" % error
        return self._message

    def _add(self, text):
        """Append ``text`` to the message (e.g. how many attempts were made)."""
        self._message += _text(text)
        self.args = (_native(self._message),)


class ServiceUnavailable(CostRasterError):
    """Transient: nothing answers at the URL (refused, reset, unknown host), or see the
    subclasses. ``.retry_after``: seconds the server asked to wait, else None;
    ``.attempts``: requests made before giving up."""

    retry_after = None
    attempts = 1

    def __init__(self, message, url=None, retry_after=None):
        CostRasterError.__init__(self, message, url)
        self.retry_after = retry_after


class ServiceTimeout(ServiceUnavailable):
    """No answer within the timeout (while connecting, or waiting for the answer)."""


class ConnectionDropped(ServiceUnavailable):
    """The connection broke before the whole answer came (a server stopped or killed
    mid-answer): no status line, cut-short headers or body, reset. ``.status`` if the
    status line arrived."""

    def __init__(self, message, url=None, status=None):
        ServiceUnavailable.__init__(self, message, url)
        self.status = status


class BadResponse(CostRasterError):
    """An answer that is not the service's JSON: not HTTP, not JSON, a missing field."""

    def __init__(self, message, url=None, status=None):
        CostRasterError.__init__(self, message, url)
        self.status = status


class MaxCostMismatch(CostRasterError, ValueError):
    """``costRaster(name, maxCost, ...)`` was given another max cost than the service's."""


class APIError(CostRasterError):
    """The service refused the request: ``.status`` (HTTP), ``.code``, ``.detail``.

    For an item of a batch, ``.status`` is None and ``.index`` the item's position.
    """

    index = None

    def __init__(self, status, code, detail, url=None, where=None):
        tail = (where or url) if status is None else "HTTP %s from %s" % (status, where or url)
        if code is not None:
            tail = u"code %s, %s" % (_text(code), _text(tail))
        message = u"%s (%s)" % (_text(detail), _text(tail))
        CostRasterError.__init__(self, message, url)
        self.status = status
        self.code = None if code is None else _tidy(_text(code))
        self.detail = _tidy(_text(detail))


class ServiceBusy(ServiceUnavailable, APIError):
    """HTTP 502, 503 (``overloaded``) or 504 (``timeout``): the service, or a gateway in
    front of it, cannot answer now. An ``APIError`` too (``.status``, ``.code``,
    ``.detail``; ``.code`` is None if the body is not the service's error body)."""

    def __init__(self, status, code, detail, url=None, where=None, retry_after=None):
        APIError.__init__(self, status, code, detail, url, where)
        self.retry_after = retry_after
        if retry_after is not None:
            self._add("; Retry-After %g s" % retry_after)


class RasterNotFound(APIError, LookupError):
    """raster_not_found: no raster of that name is loaded in the service."""


class PointOutsideRaster(APIError, ValueError):
    """point_outside_raster: start or destination lies outside the raster."""


class EndpointNoGo(APIError, ValueError):
    """endpoint_no_go: start or destination of a route lies in a NO-GO cell."""


class NoRoute(APIError, ValueError):
    """no_route: NO-GO ground closes the destination off from the start."""


class InvalidRequest(APIError, ValueError):
    """validation_error: a value the service refuses (speed over its limit, an unknown
    path or crs, neighbours other than 8 or 16, ...)."""


class RequestTooLarge(APIError, ValueError):
    """request_too_large and kin: the work or answer would exceed the service's limits."""


class NoElevation(APIError, ValueError):
    """no_elevation: a viewshed or slope_distance asked of a raster without elevation."""


class InvalidObjective(APIError, ValueError):
    """invalid_objective, unknown_layer, no_layers: an ``objective`` the raster cannot
    weigh (a weight that makes some cell cost 0 or less, a layer it does not have, layer
    terms on a raster without a layer stack); ``.code`` says which."""


_ERROR_CLASSES = {
    "raster_not_found": RasterNotFound,
    "point_outside_raster": PointOutsideRaster,
    "endpoint_no_go": EndpointNoGo,
    "no_route": NoRoute,
    "validation_error": InvalidRequest,
    "request_too_large": RequestTooLarge,
    "cost_distance_too_large": RequestTooLarge,
    "search_too_large": RequestTooLarge,
    "batch_too_large": RequestTooLarge,
    "no_elevation": NoElevation,
    "invalid_objective": InvalidObjective,
    "unknown_layer": InvalidObjective,
    "no_layers": InvalidObjective,
}


# -- arguments, checked before anything is sent ----------------------------------------


def _number(value, what, above=None, minimum=None, integral=False):
    """``value`` as a float (an int if ``integral``): TypeError unless a real number (not
    a bool; NumPy numbers are), ValueError if not finite, not > ``above``, < ``minimum``."""
    kind = numbers.Integral if integral else numbers.Real
    if isinstance(value, bool) or not isinstance(value, kind):
        raise TypeError("%s must be %s, got %r" % (
            what, "a whole number" if integral else "a number", value))
    number = int(value) if integral else float(value)
    if math.isnan(number) or math.isinf(number):
        raise ValueError("%s must be a finite number, got %r" % (what, value))
    if above is not None and not number > above:
        raise ValueError("%s must be > %g, got %r" % (what, above, value))
    if minimum is not None and number < minimum:
        raise ValueError("%s must be >= %g, got %r" % (what, minimum, value))
    return number


def _optional_number(value, what, **limits):
    return None if value is None else _number(value, what, **limits)


def _flag(value, what):
    """A yes/no option: a bool (or 0/1, NumPy's bool too); None stays None."""
    if value is None or isinstance(value, bool):
        return value
    if (isinstance(value, numbers.Integral) or type(value).__name__ == "bool_") \
            and value in (0, 1):
        return bool(value)
    raise TypeError("%s must be True or False, got %r" % (what, value))


def _word(value, what):
    """A text option (``crs``, ``path``, ``format``, ...): the service checks its value."""
    if value is None or isinstance(value, _TEXT):
        return value
    raise TypeError("%s must be a string, got %r" % (what, value))


def _sequence(value, what, example):
    """``value`` as a list: TypeError for text, dicts, sets and anything not iterable."""
    if isinstance(value, _TEXT + (bytes, dict, set, frozenset)):
        raise TypeError("%s must be %s, got %r" % (what, example, value))
    try:
        return list(value)
    except TypeError:
        pass  # raised below, so Python 3 shows no chained trace
    raise TypeError("%s must be %s, got %r" % (what, example, value))


def _point(point, what):
    """``(x, y)`` as a JSON list of two finite floats (NumPy numbers and arrays too)."""
    values = _sequence(point, what, "a pair of numbers such as (x, y)")
    if len(values) != 2:
        raise TypeError("%s must be a pair of numbers such as (x, y), got %d values: %r"
                        % (what, len(values), point))
    return [_number(v, "%s %s" % (what, "xy"[i])) for i, v in enumerate(values)]


def _points(points, what="way point"):
    """A list of ``(x, y)`` as JSON lists of floats (``None`` stays ``None``)."""
    if points is None:
        return None
    listed = _sequence(points, what + "s", "a list of points (x, y)")
    return [_point(p, "%s %d" % (what, i)) for i, p in enumerate(listed)]


def _raster_path(name):
    """``/rasters/{name}``, the name percent-encoded (as UTF-8)."""
    if not isinstance(name, _TEXT):
        raise TypeError("the raster name must be a string, got %r" % (name,))
    if not name:
        raise ValueError("the raster name is empty")
    if PY2 and isinstance(name, _UNICODE):
        name = name.encode("utf-8")
    return "/rasters/" + quote(name, safe="")


def _scenario(value, what="scenario"):
    """A scenario (or obstacle) id, or None: the service checks its form."""
    if value is None:
        return None
    if not isinstance(value, _TEXT) or not value:
        raise TypeError("%s must be a non-empty string, got %r" % (what, value))
    return str(value) if PY2 else value


def _scenario_path(raster, scenario):
    if scenario is None:
        raise TypeError("the scenario id must be a string, got None")
    return _raster_path(raster) + "/scenarios/" + quote(_scenario(scenario), safe="")


def _observers(observers):
    """Observers as the service takes them: each a dict with ``point``."""
    if isinstance(observers, dict) or not isinstance(observers, (list, tuple)) \
            or not observers:
        raise ValueError("observers must be a non-empty list of points (x, y) or dicts "
                         "with 'point', got %r" % (observers,))
    out = []
    for i, observer in enumerate(observers):
        if isinstance(observer, dict):
            if "point" not in observer:
                raise ValueError("observer %d has no 'point': %r" % (i, observer))
            observer = dict(observer)
            observer["point"] = _point(observer["point"], "observer %d" % i)
            for key in ("eye_height_m", "target_height_m"):
                _optional_number(observer.get(key), "observer %d %s" % (i, key), minimum=0)
            _optional_number(observer.get("range_m"), "observer %d range_m" % i, above=0)
            out.append(observer)
        else:
            out.append({"point": _point(observer, "observer %d" % i)})
    return out


#: The keys of an objective.
_OBJECTIVE_KEYS = ("time", "exposure", "layer")


def _objective(value, what="objective"):
    """An objective, checked: a dict with any of ``time`` (a number), ``exposure``
    (``{"weight": number, "observers": [...]}``, observers as for ``concealed_route``) and
    ``layer`` (``{name: weight}``); None stays None."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise TypeError("%s must be a dict such as {'time': 1, 'layer': {'forest': -0.3}}, "
                        "got %r" % (what, value))
    unknown = sorted(str(k) for k in value if k not in _OBJECTIVE_KEYS)
    if unknown:
        raise TypeError("%s has unknown keys %s; it takes %s"
                        % (what, ", ".join(unknown), ", ".join(_OBJECTIVE_KEYS)))
    out = {}
    if value.get("time") is not None:
        out["time"] = _number(value["time"], what + " time")
    exposure = value.get("exposure")
    if exposure is not None:
        if not isinstance(exposure, dict) or "observers" not in exposure:
            raise TypeError("%s exposure must be a dict with 'observers' (and 'weight'), got "
                            "%r" % (what, exposure))
        out["exposure"] = _put({"observers": _observers(exposure["observers"])},
                               weight=_optional_number(exposure.get("weight"),
                                                       what + " exposure weight"))
    layer = value.get("layer")
    if layer is not None:
        if not isinstance(layer, dict):
            raise TypeError("%s layer must be a dict {name: weight}, got %r" % (what, layer))
        out["layer"] = dict((_word(name, what + " layer name"),
                             _number(weight, "%s layer %s weight" % (what, name)))
                            for name, weight in layer.items())
    return out


def _put(body, **options):
    """Copy the options that are not ``None`` into ``body``."""
    for key, value in options.items():
        if value is not None:
            body[key] = value
    return body


def _snap_options(snap, snap_max_m, what=""):
    """``snap`` and ``snap_max_m``, checked (``None``: not sent)."""
    return {"snap": _flag(snap, what + "snap"),
            "snap_max_m": _optional_number(snap_max_m, what + "snap_max_m", minimum=0)}


def _route_options(max_speed_mps, corner_cutting, format, neighbours, slope_distance,
                   alternatives, max_stretch, max_shared, corridor_cells, snap=None,
                   snap_max_m=None, objective=None):
    """The options ``route`` and ``waypoints`` share, checked."""
    return {"objective": _objective(objective),
            "snap": _flag(snap, "snap"),
            "snap_max_m": _optional_number(snap_max_m, "snap_max_m", minimum=0),
            "max_speed_mps": _optional_number(max_speed_mps, "max_speed_mps", above=0),
            "corner_cutting": _flag(corner_cutting, "corner_cutting"),
            "format": _word(format, "format"),
            "neighbours": _optional_number(neighbours, "neighbours", integral=True),
            "slope_distance": _flag(slope_distance, "slope_distance"),
            "alternatives": _optional_number(alternatives, "alternatives", integral=True,
                                             minimum=1),
            "max_stretch": _optional_number(max_stretch, "max_stretch", minimum=1),
            "max_shared": _optional_number(max_shared, "max_shared", minimum=0),
            "corridor_cells": _optional_number(corridor_cells, "corridor_cells",
                                               integral=True, minimum=0)}


#: The keys of one resistance query (a ``POST /rasters/{name}/resistance`` body).
_QUERY_KEYS = ("start", "destination", "time_step_s", "max_speed_mps", "path", "crs",
               "corner_cutting", "then", "neighbours", "slope_distance", "snap",
               "snap_max_m", "objective")


def _resistance_query(start, destination, time_step_s, max_speed_mps, path=None, crs=None,
                      corner_cutting=None, then=None, neighbours=None,
                      slope_distance=None, snap=None, snap_max_m=None, objective=None,
                      what=""):
    """One resistance request body, checked (``what`` prefixes the messages)."""
    body = {"start": _point(start, what + "start"),
            "destination": _point(destination, what + "destination"),
            "time_step_s": _number(time_step_s, what + "time_step_s", above=0),
            "max_speed_mps": _number(max_speed_mps, what + "max_speed_mps", above=0)}
    return _put(body, path=_word(path, what + "path"), crs=_word(crs, what + "crs"),
                corner_cutting=_flag(corner_cutting, what + "corner_cutting"),
                then=_points(then, what + "then way point"),
                neighbours=_optional_number(neighbours, what + "neighbours", integral=True),
                slope_distance=_flag(slope_distance, what + "slope_distance"),
                objective=_objective(objective, what + "objective"),
                **_snap_options(snap, snap_max_m, what))


def _batch_query(index, query, defaults):
    """``queries[index]`` of a batch, checked; ``defaults`` fill the keys it leaves out."""
    what = "queries[%d]" % index
    if not isinstance(query, dict):
        raise TypeError("%s must be a dict with start, destination, time_step_s and "
                        "max_speed_mps, got %r" % (what, query))
    unknown = sorted(str(k) for k in query if k not in _QUERY_KEYS)
    if unknown:
        raise TypeError("%s has unknown keys %s; a query takes %s"
                        % (what, ", ".join(unknown), ", ".join(_QUERY_KEYS)))
    missing = [k for k in _QUERY_KEYS[:4] if k not in query]
    if missing:
        raise TypeError("%s lacks %s" % (what, ", ".join(missing)))
    merged = dict((k, v) for k, v in defaults.items() if v is not None)
    merged.update((str(k), v) for k, v in query.items())
    return _resistance_query(what=what + " ", **merged)


# -- the plain API --------------------------------------------------------------------


class Client(object):
    """The service's endpoints, one method each, answers as the service's JSON.

    ``url``: the service (default: env ``COSTRASTERKIT_URL``, else ``DEFAULT_URL``);
    ``timeout``: seconds for connecting and for each read (default ``DEFAULT_TIMEOUT_S``).
    ``token``: the service's bearer token, sent as ``Authorization: Bearer <token>``
    (default: env ``COSTRASTERKIT_TOKEN``, else none).
    Optional arguments left as ``None`` are not sent, so the service's defaults apply.
    ``crs``: omit for the raster's own CRS, ``"EPSG:4326"`` for (lon, lat), ``"pixel"``
    for (col, row).

    Retries (off by default): ``retries`` more attempts after a transient failure
    (``ServiceUnavailable``: refused, reset, dropped mid-answer, 502/503/504, timeout),
    never after a 4xx or any other refusal. Before retry n (1, 2, ...) the client waits
    ``backoff_s * 2 ** (n - 1)`` seconds, or the server's ``Retry-After`` if longer, at
    most ``max_wait_s``; an answer whose ``Retry-After`` exceeds ``max_wait_s`` is raised
    at once. Retrying is safe for every endpoint, the POSTs included: each is a query
    that changes nothing in the service, so asking twice gives the same answer.
    """

    def __init__(self, url=None, timeout=None, retries=0, backoff_s=0.5, max_wait_s=30.0,
                 token=None):
        url = url or os.environ.get(URL_ENV) or DEFAULT_URL
        token = token or os.environ.get(TOKEN_ENV) or None
        if token is not None and (not isinstance(token, _TEXT) or not token.strip()):
            raise TypeError("token must be a non-empty string, got %r" % (type(token),))
        self._token = None if token is None else _native(_text(token).strip())
        if not isinstance(url, _TEXT):
            raise TypeError("url must be a string such as http://HOST:PORT, got %r" % (url,))
        parts = urlsplit(url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError("the costrasterkit URL must look like http://HOST:PORT, got %r"
                             % (url,))
        self.url = _tidy(_text(url.rstrip("/")))
        if timeout is None:
            timeout = DEFAULT_TIMEOUT_S
        if not _is_number(timeout) or not 0 < timeout < float("inf"):
            raise ValueError("timeout must be a number of seconds > 0, got %r" % (timeout,))
        self.timeout = float(timeout)
        self.retries = _number(retries, "retries", minimum=0, integral=True)
        self.backoff_s = _number(backoff_s, "backoff_s", minimum=0)
        self.max_wait_s = _number(max_wait_s, "max_wait_s", minimum=0)
        # A proxy from the environment must not intercept a service on this machine.
        self._opener = build_opener(ProxyHandler({})) if parts.hostname in _LOOPBACK \
            else build_opener()

    def __repr__(self):
        return "Client(%r, timeout=%r, retries=%r)" % (self.url, self.timeout, self.retries)

    def healthz(self):
        """``GET /healthz``: status, version, loaded raster names, library versions."""
        return self._call("/healthz")

    def rasters(self):
        """``GET /rasters``: the metadata of every loaded raster, as a list."""
        return self._call("/rasters")

    def raster(self, name):
        """``GET /rasters/{name}``: CRS, bounds, resolution, shape, max_cost, NO-GO share."""
        return self._call(_raster_path(name))

    def resistance(self, raster, start, destination, time_step_s, max_speed_mps,
                   path=None, crs=None, corner_cutting=None, then=None, neighbours=None,
                   slope_distance=None, snap=None, snap_max_m=None, scenario=None,
                   objective=None):
        """``POST /rasters/{raster}/resistance``: one time step along ``path``.

        ``path``: ``"least_cost"`` (the service's default) or ``"straight"``; ``then``:
        the way points after ``destination``, walked on once it is reached in the step
        (the answer's ``waypoints_passed`` counts the way points reached);
        ``neighbours``: 8 (the default) or 16 (with knight's moves), as for ``route``;
        ``slope_distance=True``: 3-D step lengths (the raster needs elevation);
        ``snap=True``: a destination in NO-GO or out of the unit's reach is moved to the
        nearest cell the unit can reach, at most ``snap_max_m`` metres away (the answer's
        ``snapped_destination`` says where; the start never moves: in NO-GO the answer is
        resistance 1.0); ``objective``: what the least-cost path minimises, as for
        :meth:`route` (the walk still spends real time along it).
        """
        body = _resistance_query(start, destination, time_step_s, max_speed_mps, path=path,
                                 crs=crs, corner_cutting=corner_cutting, then=then,
                                 neighbours=neighbours, slope_distance=slope_distance,
                                 snap=snap, snap_max_m=snap_max_m, objective=objective)
        _put(body, scenario=_scenario(scenario))
        where = _raster_path(raster)
        key = "%s/%.15g,%.15g" % ((where[len("/rasters/"):],) + tuple(body["destination"]))
        return self._call(where + "/resistance", body, headers={ROUTE_KEY_HEADER: key})

    def resistance_batch(self, raster, queries, path=None, crs=None, corner_cutting=None,
                         neighbours=None, slope_distance=None, snap=None, snap_max_m=None,
                         scenario=None, objective=None):
        """``POST /rasters/{raster}/resistance/batch``: many time steps in one request.

        ``queries``: dicts with the keywords of :meth:`resistance` (``start``,
        ``destination``, ``time_step_s``, ``max_speed_mps`` and any of ``path``, ``crs``,
        ``corner_cutting``, ``then``, ``neighbours``, ``slope_distance``, ``snap``,
        ``snap_max_m``, ``objective``); the keyword
        arguments here apply to every query that leaves them out. All are checked before
        the request (TypeError/ValueError naming ``queries[i]``).

        Returns one entry per query, in order: the service's answer dict for a query it
        answered (the fields of :meth:`resistance`'s answer, plus ``"ok": True``), or,
        not raised, the exception the single request would have raised for one it
        refused (``PointOutsideRaster``, ``NoRoute``, ``InvalidRequest``, ...; its
        ``.index`` is the query's position and ``.status`` is None). Errors of the whole
        request (``ServiceUnavailable``, ``RequestTooLarge`` for more queries than the
        service's ``COSTRASTERKIT_MAX_BATCH``, ...) are raised. A large batch may need a
        larger ``timeout``.
        """
        defaults = {"path": path, "crs": crs, "corner_cutting": corner_cutting,
                    "neighbours": neighbours, "slope_distance": slope_distance,
                    "snap": snap, "snap_max_m": snap_max_m, "objective": objective}
        listed = _sequence(queries, "queries", "a list of dicts")
        body = _put({"queries": [_batch_query(i, q, defaults) for i, q in enumerate(listed)]},
                    scenario=_scenario(scenario))
        path_ = _raster_path(raster) + "/resistance/batch"
        answer = self._call(path_, body)
        results = _field(answer, "results", self.url)
        if not isinstance(results, list) or len(results) != len(listed):
            raise BadResponse("the service answered %s results to a batch of %d queries"
                              % (len(results) if isinstance(results, list) else "no list of",
                                 len(listed)), self.url + path_)
        return [self._batch_entry(i, r, path_) for i, r in enumerate(results)]

    def _batch_entry(self, index, result, path):
        if isinstance(result, dict) and result.get("ok") is True:
            return result
        code = _field(result, "code", self.url)
        detail = _field(result, "detail", self.url)
        cls = _ERROR_CLASSES.get(code, APIError)
        error = cls(None, code, detail, self.url + path,
                    "queries[%d] of POST %s%s" % (index, self.url, path))
        error.index = index
        return error

    def route(self, raster, start, destination, max_speed_mps=None, crs=None,
              corner_cutting=None, format=None, alternatives=None, max_stretch=None,
              max_shared=None, corridor_cells=None, neighbours=None, slope_distance=None,
              snap=None, snap_max_m=None, scenario=None, objective=None):
        """``POST /rasters/{raster}/route``: the least-cost route (``format="geojson"``;
        ``neighbours=16`` adds knight's moves; ``slope_distance=True``: 3-D lengths).

        ``alternatives=k`` (1..5) adds ``alternatives``: up to k routes, cheapest first,
        within ``max_stretch`` of the optimum, sharing at most ``max_shared`` of length.
        ``snap=True`` moves an endpoint in NO-GO, or cut off from the other, to the
        nearest usable cell at most ``snap_max_m`` away (``snapped_start``,
        ``snapped_destination`` in the answer; farther: ``NoRoute``).

        ``objective``: what the route minimises, e.g. ``{"time": 1, "exposure":
        {"weight": 5, "observers": [(x, y)]}, "layer": {"forest": -0.3}}`` (observers in
        ``crs``; layers of a raster composed from a layer stack); the answer's
        ``objective`` then gives the total and each term (``time_s``,
        ``exposed_time_s``, ``layer_time_s``). Refusals: ``InvalidObjective``.
        """
        options = _route_options(max_speed_mps, corner_cutting, format, neighbours,
                                 slope_distance, alternatives, max_stretch, max_shared,
                                 corridor_cells, snap, snap_max_m, objective)
        return self._query(raster, "route", start, destination, crs, scenario=scenario,
                           **options)

    def waypoints(self, raster, start, destination, epsilon_m=None, max_speed_mps=None,
                  crs=None, corner_cutting=None, format=None, alternatives=None,
                  max_stretch=None, max_shared=None, corridor_cells=None, neighbours=None,
                  slope_distance=None, snap=None, snap_max_m=None, scenario=None,
                  objective=None):
        """``POST /rasters/{raster}/waypoints``: the route's way points and its summary
        (``alternatives``, ``neighbours``, ``slope_distance``, ``snap`` and ``objective``
        as in :meth:`route`)."""
        options = _route_options(max_speed_mps, corner_cutting, format, neighbours,
                                 slope_distance, alternatives, max_stretch, max_shared,
                                 corridor_cells, snap, snap_max_m, objective)
        options["epsilon_m"] = _optional_number(epsilon_m, "epsilon_m", minimum=0)
        return self._query(raster, "waypoints", start, destination, crs, scenario=scenario,
                           **options)

    def path_check(self, raster, waypoints, max_speed_mps, crs=None, corner_cutting=None,
                   epsilon_m=None, format=None, neighbours=None, slope_distance=None,
                   snap=None, snap_max_m=None, scenario=None, objective=None):
        """``POST /rasters/{raster}/path/check``: each leg's straight passability, first
        NO-GO point, straight time, and the least-cost detour of a blocked leg
        (``neighbours`` and ``slope_distance`` as in :meth:`route`, for the detours;
        ``slope_distance`` makes the straight legs 3-D long too; with ``snap=True`` also
        to and from a way point in NO-GO, as :meth:`route` snaps; ``objective`` as in
        :meth:`route`, for the detours)."""
        body = {"waypoints": _points(waypoints),
                "max_speed_mps": _number(max_speed_mps, "max_speed_mps", above=0)}
        _put(body, crs=_word(crs, "crs"), corner_cutting=_flag(corner_cutting, "corner_cutting"),
             epsilon_m=_optional_number(epsilon_m, "epsilon_m", minimum=0),
             format=_word(format, "format"),
             neighbours=_optional_number(neighbours, "neighbours", integral=True),
             slope_distance=_flag(slope_distance, "slope_distance"),
             objective=_objective(objective),
             scenario=_scenario(scenario), **_snap_options(snap, snap_max_m))
        return self._call(_raster_path(raster) + "/path/check", body)

    def line(self, raster, start, destination, crs=None, scenario=None):
        """``POST /rasters/{raster}/line``: the straight line's cells and their resistance."""
        return self._query(raster, "line", start, destination, crs, scenario=scenario)

    def cost_distance(self, raster, sources, max_cost_m=None, corner_cutting=None,
                      output=None, crs=None, scenario=None):
        """``POST /rasters/{raster}/cost-distance``: the GeoTIFF's bytes.

        ``sources``: one or more points; ``output``: ``"cost"`` (float32 accumulated cost,
        the default) or ``"direction"`` (uint8 back-link codes, 1 = east clockwise to
        8 = north-east, 0 = source, 255 = unreached).
        """
        body = {"sources": _points(sources, "source")}
        _put(body, max_cost_m=_optional_number(max_cost_m, "max_cost_m", minimum=0),
             corner_cutting=_flag(corner_cutting, "corner_cutting"),
             output=_word(output, "output"), crs=_word(crs, "crs"),
             scenario=_scenario(scenario))
        return self._call(_raster_path(raster) + "/cost-distance", body, tiff=True)

    def isochrone(self, raster, point, max_speed_mps, times_s, generalize_m=None,
                  corner_cutting=None, format=None, crs=None, coordinates=None, scenario=None):
        """``POST /rasters/{raster}/isochrone``: a GeoJSON FeatureCollection (one polygon per
        budget in ``times_s``), or with ``format="geotiff"`` the travel-time GeoTIFF's bytes.

        ``coordinates``: the polygons' coordinates, ``"lonlat"`` (the service's default,
        RFC 7946) or ``"map"`` (the raster's CRS); ``crs`` is that of ``point``.
        """
        budgets = _sequence(times_s, "times_s", "a list of seconds")
        body = {"point": _point(point, "point"),
                "max_speed_mps": _number(max_speed_mps, "max_speed_mps", above=0),
                "times_s": [_number(t, "times_s[%d]" % i, above=0)
                            for i, t in enumerate(budgets)]}
        _put(body, generalize_m=_optional_number(generalize_m, "generalize_m", minimum=0),
             corner_cutting=_flag(corner_cutting, "corner_cutting"),
             format=_word(format, "format"), crs=_word(crs, "crs"),
             coordinates=_word(coordinates, "coordinates"), scenario=_scenario(scenario))
        return self._call(_raster_path(raster) + "/isochrone", body, tiff=format == "geotiff")

    # -- scenarios -----------------------------------------------------------------------

    def put_scenario(self, raster, scenario, obstacles):
        """``PUT /rasters/{raster}/scenarios/{scenario}``: replace the scenario's obstacles.

        ``obstacles``: dicts ``{"id": "bridge-1", "geometry": <GeoJSON geometry>,
        "effect": "no_go"}`` (optional ``crs``, ``width_m`` for lines, ``radius_m`` for
        points; effects ``"no_go"``, ``"go"``, ``{"set": v}``, ``{"add": v}``,
        ``{"multiply": f}``). Returns the stored scenario with the cells each changed;
        it is on disk when this returns.
        """
        listed = _sequence(obstacles, "obstacles", "a list of dicts")
        for i, obstacle in enumerate(listed):
            if not isinstance(obstacle, dict):
                raise TypeError("obstacles[%d] must be a dict, got %r" % (i, obstacle))
        return self._call(_scenario_path(raster, scenario), {"obstacles": listed},
                          method="PUT")

    def scenario(self, raster, scenario):
        """``GET /rasters/{raster}/scenarios/{scenario}``: its obstacles and their cells."""
        return self._call(_scenario_path(raster, scenario))

    def scenarios(self, raster):
        """``GET /rasters/{raster}/scenarios``: a summary of each scenario of the raster."""
        return self._call(_raster_path(raster) + "/scenarios")

    def delete_scenario(self, raster, scenario):
        """``DELETE /rasters/{raster}/scenarios/{scenario}``."""
        return self._call(_scenario_path(raster, scenario), method="DELETE")

    def put_obstacle(self, raster, scenario, obstacle):
        """``PUT .../scenarios/{scenario}/obstacles/{id}``: add or replace one obstacle."""
        if not isinstance(obstacle, dict) or not isinstance(obstacle.get("id"), _TEXT):
            raise TypeError("obstacle must be a dict with a string id, got %r" % (obstacle,))
        path = _scenario_path(raster, scenario) + "/obstacles/" + quote(obstacle["id"], safe="")
        return self._call(path, obstacle, method="PUT")

    def delete_obstacle(self, raster, scenario, obstacle_id):
        """``DELETE .../scenarios/{scenario}/obstacles/{id}``: remove one obstacle."""
        path = (_scenario_path(raster, scenario) + "/obstacles/"
                + quote(_scenario(obstacle_id, "obstacle_id"), safe=""))
        return self._call(path, method="DELETE")

    # -- sight ---------------------------------------------------------------------------

    def viewshed(self, raster, observers, crs=None, scenario=None):
        """``POST /rasters/{raster}/viewshed``: what the observers see (a summary).

        ``observers``: points ``(x, y)`` or dicts ``{"point": (x, y), "eye_height_m": 2,
        "target_height_m": 2, "range_m": 3000}`` (omitted keys: the service's defaults).
        """
        body = _put({"observers": _observers(observers)}, crs=_word(crs, "crs"),
                    scenario=_scenario(scenario))
        return self._call(_raster_path(raster) + "/viewshed", body)

    def concealed_route(self, raster, start, destination, observers, exposure_weight=None,
                        max_speed_mps=None, crs=None, corner_cutting=None,
                        slope_distance=None, epsilon_m=None, format=None, neighbours=None,
                        alternatives=None, max_stretch=None, max_shared=None,
                        corridor_cells=None, snap=None, snap_max_m=None, scenario=None):
        """``POST /rasters/{raster}/route/concealed``: the route minimising ``time +
        exposure_weight * exposed time``, with its exposed time and share (and, with
        ``epsilon_m``, its way points); ``neighbours``, ``slope_distance``, the
        alternatives and ``snap`` as in :meth:`route`."""
        options = _route_options(max_speed_mps, corner_cutting, format, neighbours,
                                 slope_distance, alternatives, max_stretch, max_shared,
                                 corridor_cells)
        options.update(_snap_options(snap, snap_max_m))
        return self._query(
            raster, "route/concealed", start, destination, crs,
            observers=_observers(observers),
            exposure_weight=_optional_number(exposure_weight, "exposure_weight", minimum=0),
            epsilon_m=_optional_number(epsilon_m, "epsilon_m", minimum=0),
            scenario=_scenario(scenario), **options)

    # -- HTTP ---------------------------------------------------------------------------

    def _query(self, raster, endpoint, start, destination, crs, scenario=None, **options):
        body = {"start": _point(start, "start"),
                "destination": _point(destination, "destination")}
        options["crs"] = _word(crs, "crs")
        options["scenario"] = _scenario(scenario)
        return self._call(_raster_path(raster) + "/" + endpoint, _put(body, **options))

    def _call(self, path, body=None, tiff=False, method=None, headers=None):
        """Send one request, again after a transient failure as ``retries`` allows; the
        decoded JSON answer (with ``tiff``: the GeoTIFF's bytes), or one of this module's
        errors."""
        url = self.url + path
        extra = headers or {}
        headers = {"Accept": "image/tiff, application/json" if tiff else "application/json",
                   "User-Agent": "costrasterkit-client/%s (Python %s)"
                                 % (__version__, sys.version.split()[0])}
        headers.update(extra)
        if self._token is not None:
            headers["Authorization"] = "Bearer " + self._token
        data = None
        if body is not None:
            data = json.dumps(body).encode("utf-8")
            headers["Content-Type"] = "application/json"
        method = method or ("GET" if data is None else "POST")
        where = "%s %s" % (method, url)
        attempt = 1
        while True:
            try:
                return self._send(url, data, headers, where, tiff, method)
            except ServiceUnavailable as exc:
                wait = self._wait_before_retry(exc, attempt)
                if wait is None:
                    exc.attempts = attempt
                    if attempt > 1:
                        exc._add(" (gave up after %d attempts)" % attempt)
                    raise
            time.sleep(wait)
            attempt += 1

    def _wait_before_retry(self, exc, attempt):
        """Seconds to wait before attempt ``attempt + 1``, or None to give up."""
        if attempt > self.retries:
            return None
        wait = min(self.backoff_s * 2 ** (attempt - 1), self.max_wait_s)
        if exc.retry_after is not None:
            if exc.retry_after > self.max_wait_s:
                exc._add(" (not retried: Retry-After %g s is longer than max_wait_s %g s)"
                         % (exc.retry_after, self.max_wait_s))
                return None
            wait = max(wait, exc.retry_after)
        return wait

    def _send(self, url, data, headers, where, tiff, method="GET"):
        """One request: the answer, or raises one of this module's errors."""
        error = None  # raised after the except blocks, so Python 3 shows no chained trace
        request = Request(url, data, headers)
        if method in ("PUT", "DELETE"):  # urllib2's Request takes no method argument
            request.get_method = lambda: method
        try:
            response = self._opener.open(request, timeout=self.timeout)
            kind = response.info().get("Content-Type", "")
            raw = _read(response, where, url)
        except HTTPError as exc:
            error = self._refusal(exc, where, url)
        except URLError as exc:
            error = self._unreachable(exc.reason, where, url)
        except socket.timeout as exc:
            error = self._unreachable(exc, where, url)
        except HTTPException as exc:  # before socket.error: RemoteDisconnected is both
            error = _broken(exc, where, url)
        except socket.error as exc:
            error = self._unreachable(exc, where, url)
        except ConnectionDropped as exc:
            error = exc
        if error is None and tiff:
            if kind.startswith("image/tiff"):
                return raw
            error = BadResponse("the answer to %s is not a GeoTIFF (Content-Type %r): %s"
                                % (where, kind, _excerpt(raw)), url, 200)
        if error is None:
            answer, error = _decode(raw, where, url, 200)
        if error is not None:
            raise error
        return answer

    def _unreachable(self, reason, where, url):
        if isinstance(reason, socket.timeout):
            return ServiceTimeout(
                "no answer from the costrasterkit service at %s within %g s (%s); it may be "
                "busy or stuck: check %s/healthz, or pass a larger timeout=" %
                (self.url, self.timeout, where, self.url), url)
        if isinstance(reason, HTTPException):
            return _broken(reason, where, url)
        code = getattr(reason, "errno", None)
        if code in _REFUSED:
            return ServiceUnavailable(
                "connection refused: no costrasterkit service is listening at %s (%s); %s"
                % (self.url, where, START_HINT), url)
        if code in _DROPPED:
            return ConnectionDropped(
                "the connection to the costrasterkit service at %s was lost during %s (%s); "
                "was it stopped or restarted?" % (self.url, where, reason), url)
        return ServiceUnavailable(
            "cannot reach the costrasterkit service at %s (%s): %s; is it running? %s"
            % (self.url, where, reason, START_HINT), url)

    def _refusal(self, exc, where, url):
        """An HTTP error status: the service's ``{"detail", "code"}`` as an APIError
        (ServiceBusy for 502/503/504, with or without that body)."""
        status = exc.code
        retry_after = _retry_after(exc.info())
        try:
            raw = _read(exc, where, url, empty_is_dropped=False)
        except ConnectionDropped as dropped:
            dropped.retry_after = retry_after
            return dropped
        except (HTTPException, socket.error) as read_error:
            return ConnectionDropped("HTTP %s from %s with an unreadable body (%s: %s)"
                                     % (status, where, type(read_error).__name__,
                                        read_error), url, status)
        answer, bad = _decode(raw, where, url, status)
        if not (bad is None and isinstance(answer, dict)
                and isinstance(answer.get("code"), _TEXT)
                and isinstance(answer.get("detail"), _TEXT)):
            if status in _BUSY:
                detail = ("HTTP %s %s without the service's error body (a gateway or proxy "
                          "in front of it?): %s" % (status, exc.msg, _excerpt(raw)))
                return ServiceBusy(status, None, detail, url, where, retry_after)
            return bad or BadResponse("HTTP %s from %s, not a costrasterkit error body: %s"
                                      % (status, where, _excerpt(raw)), url, status)
        if status in _BUSY:
            return ServiceBusy(status, answer["code"], answer["detail"], url, where,
                               retry_after)
        cls = _ERROR_CLASSES.get(answer["code"], APIError)
        return cls(status, answer["code"], answer["detail"], url, where)


def _broken(exc, where, url):
    """An HTTP-level failure: ConnectionDropped if the server hung up mid-answer (no
    status line, a cut-short status line, headers or body), else BadResponse (not HTTP)."""
    line = getattr(exc, "line", None)
    name = type(exc).__name__
    if name in ("IncompleteRead", "RemoteDisconnected") or (
            name == "BadStatusLine" and (line in ("", "''") or str(line).startswith(
                ("No status line", "HTTP/")))):
        return ConnectionDropped("the costrasterkit service closed the connection before "
                                 "its whole answer to %s (%s: %s); was it stopped or "
                                 "restarted?" % (where, name, exc), url)
    return BadResponse("the answer to %s is not valid HTTP (%s: %s)" % (where, name, exc),
                       url)


def _retry_after(headers):
    """Seconds from a ``Retry-After`` header (seconds or an HTTP date), else None."""
    value = (headers.get("Retry-After") or "").strip() if headers is not None else ""
    if not value:
        return None
    try:
        seconds = float(value)
    except ValueError:
        date = parsedate_tz(value)
        if date is None:
            return None
        seconds = mktime_tz(date) - time.time()
    if math.isnan(seconds) or math.isinf(seconds):
        return None
    return max(0.0, seconds)


def _read(response, where, url, empty_is_dropped=True):
    """The whole body; ConnectionDropped if it is shorter than its Content-Length said,
    or (``empty_is_dropped``) empty without one: the server hung up after the headers."""
    try:
        raw = response.read()
    finally:
        response.close()
    info = response.info()
    length = info.get("Content-Length")
    if length is not None and length.strip().isdigit() and len(raw) != int(length):
        # Python 3 raises IncompleteRead itself; Python 2 hands over what it got.
        raise ConnectionDropped("the answer to %s was cut short: %d of %s bytes; was the "
                                "service stopped or restarted?"
                                % (where, len(raw), length.strip()), url, response.getcode())
    chunked = "chunked" in info.get("Transfer-Encoding", "")
    if empty_is_dropped and not raw and length is None and not chunked:
        raise ConnectionDropped("the answer to %s was cut short: headers without an end or "
                                "a body; was the service stopped or restarted?" % (where,),
                                url, response.getcode())
    return raw


def _decode(raw, where, url, status):
    """``(answer, None)``, or ``(None, BadResponse)`` if ``raw`` is not UTF-8 JSON."""
    try:
        answer = json.loads(raw.decode("utf-8"))
    except ValueError:  # also UnicodeDecodeError and json's decode error
        return None, BadResponse("the answer to %s (HTTP %s) is not JSON: %s"
                                 % (where, status, _excerpt(raw)), url, status)
    return (_tidy_json(answer) if PY2 else answer), None


def _is_number(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _excerpt(raw, limit=200):
    text = raw[:limit].decode("utf-8", "replace")
    return repr(text) + (" ... (%d bytes)" % len(raw) if len(raw) > limit else "")


def _field(answer, key, url):
    """``answer[key]``, or BadResponse if the service's answer lacks it."""
    if not isinstance(answer, dict) or key not in answer:
        raise BadResponse("the service at %s answered without %r: %s"
                          % (url, key, _excerpt(json.dumps(answer).encode("utf-8"))), url)
    return answer[key]


# -- the thesis' interface --------------------------------------------------------------


#: How far the thesis methods snap an endpoint by default (metres): anywhere in a raster.
THESIS_SNAP_MAX_M = 1000000.0


class costRaster(object):  # the thesis' name
    """A raster on the service, as the thesis' ``costRaster(filename, maxCost, epsilon)``.

    ``filename``: the raster's name on the service, or a path whose stem is that name;
    ``maxCost``: must equal the service's ``max_cost`` for it (else ``MaxCostMismatch``);
    ``epsilon``: way-point tolerance in metres (>= 0); ``coordinates``: ``"map"`` (x, y in
    the raster's CRS) or ``"pixel"`` (col, row); ``url``, ``timeout``, ``retries``,
    ``backoff_s``, ``max_wait_s``, ``token``: as for :class:`Client` (retries are off by
    default; every request is a query, safe to retry); ``scenario``: the id of a scenario
    of the raster (obstacles an instructor put) every call answers on, None for the raster
    as loaded (the attribute ``scenario`` may be changed between calls). Arguments are
    checked first (TypeError, ValueError), then the service is contacted at once, so a
    wrong name, URL, max cost or scenario fails here rather than during the simulation.

    ``snap`` (default on): the methods that route ask the service to snap an endpoint in
    NO-GO, or cut off from the other, to the nearest cell it can use, at most
    ``snap_max_m`` metres away (default ``THESIS_SNAP_MAX_M``: anywhere in the raster).
    So ``timesliceResistance`` returns a number for any two points inside the raster (a
    destination an instructor clicked in the sea is replaced by the nearest shore the
    unit can reach; a unit standing in NO-GO gets 1.0), and the way-point methods end at
    the snapped point. ``snap=False`` raises ``EndpointNoGo`` / ``NoRoute`` instead.
    """

    def __init__(self, filename, maxCost, epsilon, url=None, timeout=None,
                 coordinates="map", retries=0, backoff_s=0.5, max_wait_s=30.0, snap=True,
                 snap_max_m=THESIS_SNAP_MAX_M, scenario=None, token=None):
        if hasattr(filename, "__fspath__"):  # a pathlib.Path on Python 3
            filename = filename.__fspath__()
        if not isinstance(filename, _TEXT):
            raise TypeError("filename must be the raster's name or a path, got %r"
                            % (filename,))
        name = _tidy(_text(filename))
        name = re.split(r"[\\/]", name)[-1].rsplit(".", 1)[0]  # a path's stem
        if not name:
            raise ValueError("filename %r names no raster" % (filename,))
        maxCost = _number(maxCost, "maxCost (the raster's max cost)", above=0)
        self.epsilon = _number(epsilon, "epsilon (the way-point tolerance in metres)",
                               minimum=0)
        _crs_of(coordinates)  # refuses anything but "map" and "pixel" before any request
        scenario = _scenario(scenario)
        self.coordinates = coordinates
        self.snap = _flag(snap, "snap")
        self.snap_max_m = _optional_number(snap_max_m, "snap_max_m", minimum=0)
        self.client = Client(url, timeout, retries, backoff_s, max_wait_s, token)
        self.filename = filename
        self.name = name
        self.info = self.client.raster(self.name)
        service_max = _field(self.info, "max_cost", self.client.url)
        if maxCost != service_max:
            raise MaxCostMismatch(
                u"maxCost %s does not match raster '%s' on %s, whose max_cost is %s (from "
                u"its GeoTIFF tag COSTRASTERKIT_MAX_COST, else 90); pass %s, or rebuild "
                u"the raster" % (_text("%g" % maxCost), _text(self.name), _text(self.client.url),
                                 service_max, service_max), self.client.url)
        self.maxCost = service_max
        #: The scenario every call answers on (None: the raster as loaded); may be changed.
        self.scenario = scenario
        if self.scenario is not None:  # an unknown one fails here: APIError scenario_not_found
            self.client.scenario(self.name, self.scenario)

    def __repr__(self):
        return "costRaster(%r, %r, %r, url=%r)" % (self.name, self.maxCost, self.epsilon,
                                                   self.client.url)

    def timesliceResistance(self, start, dest, time, unitRawSpeed, shpath=True,
                            coordinates=None, neighbours=None, slope_distance=None):
        """Resistance in [0, 1] over one time step of ``time`` s at top speed
        ``unitRawSpeed`` m/s, along the least-cost path (``shpath``) or the straight line
        (``neighbours=16``: knight's moves too; ``slope_distance=True``: 3-D lengths).
        With ``snap`` (the default) a number for any two points inside the raster."""
        answer = self.client.resistance(
            self.name, start, dest, time, unitRawSpeed, path=_path_of(shpath),
            crs=self._crs(coordinates), neighbours=neighbours, slope_distance=slope_distance,
            scenario=self.scenario, **self._snapping())
        return self._resistance_of(answer)

    def timeslicesResistance(self, steps, shpath=True, coordinates=None, neighbours=None,
                             slope_distance=None):
        """Resistances of many time steps in one request: ``steps`` is a list of
        ``(start, dest, time, unitRawSpeed)`` as for :meth:`timesliceResistance`.

        Returns a list in the order of ``steps``: a float in [0, 1] for each step the
        service answered, and for a step it refused the exception the single call would
        have raised (not raised: ``PointOutsideRaster``, ``EndpointNoGo``, ``NoRoute``,
        ...; ``.index`` is the step's position), so one unit off the map does not stop
        the others, and ``top_speed * (1 - r)`` on a refused step fails loudly::

            for unit, r in zip(units, terrain.timeslicesResistance(steps)):
                if isinstance(r, CostRasterError):
                    unit.stop(r)                      # or pause, log r.detail, ...
                else:
                    unit.speed = unit.top_speed * (1 - r)

        A bad argument raises (TypeError/ValueError naming ``queries[i]``), as does a
        failure of the whole request (``ServiceUnavailable``, ``RequestTooLarge`` beyond
        the service's batch limit, 2000 steps by default).
        """
        listed = _sequence(steps, "steps", "a list of (start, dest, time, unitRawSpeed)")
        queries = []
        for i, step in enumerate(listed):
            parts = _sequence(step, "steps[%d]" % i, "(start, dest, time, unitRawSpeed)")
            if len(parts) != 4:
                raise TypeError("steps[%d] must be (start, dest, time, unitRawSpeed), got %r"
                                % (i, step))
            queries.append(dict(zip(_QUERY_KEYS, parts)))
        path, crs = _path_of(shpath), self._crs(coordinates)
        if not queries:
            return []
        results = self.client.resistance_batch(
            self.name, queries, path=path, crs=crs, neighbours=neighbours,
            slope_distance=slope_distance, scenario=self.scenario, **self._snapping())
        return [r if isinstance(r, CostRasterError) else self._resistance_of(r)
                for r in results]

    def _resistance_of(self, answer):
        resistance = _field(answer, "resistance", self.client.url)
        if not _is_number(resistance) or not 0.0 <= resistance <= 1.0:
            raise BadResponse("the service answered resistance %r, not a number in [0, 1]"
                              % (resistance,), self.client.url)
        return float(resistance)

    def shortest_path_waypoints(self, start, dest, coordinates=None, neighbours=None,
                                slope_distance=None):
        """Way points ``[(x, y), ...]`` of the least-cost route, start and dest included
        (with ``snap``, the snapped ones: the answer ends where the unit can get)."""
        crs = self._crs(coordinates)
        answer = self.client.waypoints(self.name, start, dest, epsilon_m=self.epsilon,
                                       crs=crs, neighbours=neighbours,
                                       slope_distance=slope_distance, scenario=self.scenario,
                                       **self._snapping())
        return self._waypoints_of(answer, answer, crs)

    def concealed_waypoints(self, start, dest, observers, exposureWeight=None,
                            coordinates=None, slope_distance=None):
        """Way points ``[(x, y), ...]`` of the route that keeps out of the observers'
        sight (minimising time + ``exposureWeight`` x exposed time), start and dest
        included. ``observers`` as for :meth:`Client.concealed_route`, in the same
        ``coordinates`` as the points."""
        crs = self._crs(coordinates)
        answer = self.client.concealed_route(self.name, start, dest, observers,
                                             exposure_weight=exposureWeight,
                                             epsilon_m=self.epsilon, crs=crs,
                                             slope_distance=slope_distance,
                                             scenario=self.scenario, **self._snapping())
        return self._waypoints_of(answer, answer, crs)

    def alternative_routes(self, start, dest, k, coordinates=None, neighbours=None,
                           slope_distance=None):
        """Up to ``k`` good routes, cheapest first, each as way points ``[(x, y), ...]``
        (the first is :meth:`shortest_path_waypoints`); fewer if no more differ enough."""
        k = _number(k, "k (the number of routes)", integral=True, minimum=1)
        crs = self._crs(coordinates)
        answer = self.client.waypoints(self.name, start, dest, epsilon_m=self.epsilon,
                                       crs=crs, alternatives=k, neighbours=neighbours,
                                       slope_distance=slope_distance, scenario=self.scenario,
                                       **self._snapping())
        routes = _field(answer, "alternatives", self.client.url) if k > 1 else [answer]
        return [self._waypoints_of(route, answer, crs) for route in routes]

    def check_path(self, waypoints, unitRawSpeed=1.0, coordinates=None):
        """The service's check of a path of way points (times at ``unitRawSpeed`` m/s):
        a dict with ``all_passable``, ``straight_time_s``, ``total_time_s`` and ``legs``,
        each with ``passable``, ``first_no_go`` and, if blocked, ``detour`` way points."""
        return self.client.path_check(self.name, waypoints, unitRawSpeed,
                                      crs=self._crs(coordinates), epsilon_m=self.epsilon,
                                      scenario=self.scenario, **self._snapping())

    def _snapping(self):
        """The snap options every routing method sends."""
        if not self.snap:
            return {}
        return {"snap": True, "snap_max_m": self.snap_max_m}

    def _crs(self, coordinates):
        return _crs_of(self.coordinates if coordinates is None else coordinates)

    def _waypoints_of(self, route, answer, crs):
        """``route``'s way points as floats, or as cells in pixel mode (``answer``: the
        whole answer, whose ``start_cell`` anchors the grid)."""
        points = [(float(x), float(y)) for x, y in _field(route, "waypoints", self.client.url)]
        if crs != "pixel":
            return points
        cell_of = _grid(self.info, _field(answer, "start_cell", self.client.url),
                        self.client.url)
        return [cell_of(point) for point in points]


def _grid(info, anchor, url):
    """A function from map ``(x, y)`` to ``(col, row)`` on the raster of ``info`` (its
    bounds and resolution), oriented by ``anchor``, a cell of the answer (col, row, x, y).
    So pixel mode needs no request per way point."""
    try:
        minx, miny, maxx, maxy = [float(v) for v in info["bounds"]]
        res_x, res_y = [float(v) for v in info["resolution"]]
        col, row = int(anchor["col"]), int(anchor["row"])
        x, y = float(anchor["x"]), float(anchor["y"])
        ok = res_x > 0 and res_y > 0
    except (KeyError, TypeError, ValueError):
        ok = False
    if not ok:
        raise BadResponse("the service at %s gave no bounds, resolution or start_cell to "
                          "turn way points into cells: %r, %r" % (url, info, anchor), url)
    # Which edge is column 0 and row 0 on? North-up grids: west and north.
    x0, step_x = (minx, res_x) if abs((x - minx) / res_x - (col + 0.5)) < 0.01 \
        else (maxx, -res_x)
    y0, step_y = (maxy, -res_y) if abs((maxy - y) / res_y - (row + 0.5)) < 0.01 \
        else (miny, res_y)

    def cell_of(point):
        return (int(math.floor((point[0] - x0) / step_x)),
                int(math.floor((point[1] - y0) / step_y)))

    if cell_of((x, y)) != (col, row):
        raise BadResponse("the service at %s answered a start cell %r that is not on the "
                          "grid of bounds %r and resolution %r" % (url, anchor, info["bounds"],
                                                                   info["resolution"]), url)
    return cell_of


def _path_of(shpath):
    return "least_cost" if _flag(shpath, "shpath") else "straight"


def _crs_of(coordinates):
    """``"map"`` -> None (the raster's CRS), ``"pixel"`` -> ``"pixel"``."""
    if coordinates == "map":
        return None
    if coordinates == "pixel":
        return "pixel"
    raise ValueError("coordinates must be 'map' (x, y) or 'pixel' (col, row), got %r"
                     % (coordinates,))
