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

How SANDIS applies ``resistance``: every time step, for every moving unit, ask
``timesliceResistance(position, next_way_point, time_step_s, top_speed)`` and move the
unit at ``top_speed * (1 - resistance)`` for that step (multiply the unit's speed on open
ground, not the previous step's reduced speed). Ask again each step from the new
position, and when a way point is reached ask towards the next one. ``resistance`` is in
[0, 1]: 0 on a road, 1 if the unit cannot move at all (it starts in NO-GO).

Points are map coordinates ``(x, y)`` in the raster's CRS; ``coordinates="pixel"`` (on
the constructor or per call) takes ``(col, row)`` and gives way points as ``(col, row)``.

``Client(url=None, timeout=None)`` is the plain API for new code: one method per
endpoint, returning the service's JSON as dicts and lists (see its docstring).

Every call has a timeout (``DEFAULT_TIMEOUT_S`` seconds unless told otherwise, for the
connection and for each read). Errors are raised, never replaced by a default value::

    CostRasterError                  anything this module raises about the service
    +-- ServiceUnavailable           nothing reachable at the URL (refused, reset, DNS)
    |   +-- ServiceTimeout           no answer within the timeout
    +-- BadResponse                  an answer that is not the service's JSON (.status)
    +-- MaxCostMismatch (ValueError) costRaster's maxCost differs from the service's
    +-- APIError                     the service refused: .status, .code, .detail;
        |                            raised as is for other codes (internal_error, ...)
        +-- RasterNotFound      (LookupError)  raster_not_found
        +-- PointOutsideRaster  (ValueError)   point_outside_raster
        +-- EndpointNoGo        (ValueError)   endpoint_no_go
        +-- NoRoute             (ValueError)   no_route
        +-- InvalidRequest      (ValueError)   validation_error
        +-- RequestTooLarge     (ValueError)   request_too_large

If the service is down, calls raise ``ServiceUnavailable`` (its message names the URL
and how to start the service); the simulator decides what to do (pause the scenario,
or run that step without terrain), the client never guesses.
"""

import errno
import json
import numbers
import os
import re
import socket
import sys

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
_TEXT = (str, type(u""))  # str and unicode on Python 2

__version__ = "0.1.0"
__all__ = [
    "APIError", "BadResponse", "Client", "CostRasterError", "DEFAULT_TIMEOUT_S",
    "DEFAULT_URL", "EndpointNoGo", "InvalidRequest", "MaxCostMismatch", "NoRoute",
    "PointOutsideRaster", "RasterNotFound", "RequestTooLarge", "ServiceTimeout",
    "ServiceUnavailable", "costRaster",
]

DEFAULT_URL = "http://127.0.0.1:8000"
DEFAULT_TIMEOUT_S = 5.0
URL_ENV = "COSTRASTERKIT_URL"
START_HINT = ("start it with `make serve` in the costrasterkit folder (or `costrasterkit "
              "serve --rasters DIR --port PORT`), or point the client at a running one "
              "with url=... or the environment variable " + URL_ENV)
_LOOPBACK = ("127.0.0.1", "localhost", "::1")
_REFUSED = (errno.ECONNREFUSED, 10061)  # 10061: WSAECONNREFUSED on Windows


def _native(text):
    """A message Python 2 can print (str, not unicode); unchanged on Python 3."""
    if PY2 and isinstance(text, type(u"")):
        return text.encode("utf-8")
    return text


# -- errors ---------------------------------------------------------------------------


class CostRasterError(Exception):
    """Root of every error this module raises about the service; ``.url`` it concerns."""

    def __init__(self, message, url=None):
        Exception.__init__(self, _native(message))
        self.url = url


class ServiceUnavailable(CostRasterError):
    """Nothing answers at the URL (connection refused or reset, unknown host)."""


class ServiceTimeout(ServiceUnavailable):
    """No answer within the timeout (while connecting, or waiting for the answer)."""


class BadResponse(CostRasterError):
    """An answer that is not the service's JSON: not HTTP, cut short, not JSON."""

    def __init__(self, message, url=None, status=None):
        CostRasterError.__init__(self, message, url)
        self.status = status


class MaxCostMismatch(CostRasterError, ValueError):
    """``costRaster(name, maxCost, ...)`` was given another max cost than the service's."""


class APIError(CostRasterError):
    """The service refused the request: ``.status`` (HTTP), ``.code``, ``.detail``."""

    def __init__(self, status, code, detail, url=None, where=None):
        message = "%s (code %s, HTTP %s from %s)" % (detail, code, status, where or url)
        CostRasterError.__init__(self, message, url)
        self.status = status
        self.code = code
        self.detail = detail


class RasterNotFound(APIError, LookupError):
    """raster_not_found: no raster of that name is loaded in the service."""


class PointOutsideRaster(APIError, ValueError):
    """point_outside_raster: start or destination lies outside the raster."""


class EndpointNoGo(APIError, ValueError):
    """endpoint_no_go: start or destination of a route lies in a NO-GO cell."""


class NoRoute(APIError, ValueError):
    """no_route: NO-GO ground closes the destination off from the start."""


class InvalidRequest(APIError, ValueError):
    """validation_error: a malformed value (speed <= 0, NaN, unknown path or crs, ...)."""


class RequestTooLarge(APIError, ValueError):
    """request_too_large: the answer would list more cells than the service allows."""


class NoElevation(APIError, ValueError):
    """no_elevation: a viewshed or slope_distance asked of a raster without elevation."""


_ERROR_CLASSES = {
    "raster_not_found": RasterNotFound,
    "point_outside_raster": PointOutsideRaster,
    "endpoint_no_go": EndpointNoGo,
    "no_route": NoRoute,
    "validation_error": InvalidRequest,
    "request_too_large": RequestTooLarge,
    "cost_distance_too_large": RequestTooLarge,
    "search_too_large": RequestTooLarge,
    "no_elevation": NoElevation,
}


# -- the plain API --------------------------------------------------------------------


class Client(object):
    """The service's endpoints, one method each, answers as the service's JSON.

    ``url``: the service (default: env ``COSTRASTERKIT_URL``, else ``DEFAULT_URL``);
    ``timeout``: seconds for connecting and for each read (default ``DEFAULT_TIMEOUT_S``).
    Optional arguments left as ``None`` are not sent, so the service's defaults apply.
    ``crs``: omit for the raster's own CRS, ``"EPSG:4326"`` for (lon, lat), ``"pixel"``
    for (col, row).
    """

    def __init__(self, url=None, timeout=None):
        url = url or os.environ.get(URL_ENV) or DEFAULT_URL
        parts = urlsplit(url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError("the costrasterkit URL must look like http://HOST:PORT, got %r"
                             % (url,))
        self.url = url.rstrip("/")
        if timeout is None:
            timeout = DEFAULT_TIMEOUT_S
        if not _is_number(timeout) or not 0 < timeout < float("inf"):
            raise ValueError("timeout must be a number of seconds > 0, got %r" % (timeout,))
        self.timeout = float(timeout)
        # A proxy from the environment must not intercept a service on this machine.
        self._opener = build_opener(ProxyHandler({})) if parts.hostname in _LOOPBACK \
            else build_opener()

    def __repr__(self):
        return "Client(%r, timeout=%r)" % (self.url, self.timeout)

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
                   slope_distance=None):
        """``POST /rasters/{raster}/resistance``: one time step along ``path``.

        ``path``: ``"least_cost"`` (the service's default) or ``"straight"``; ``then``:
        the way points after ``destination``, walked on once it is reached in the step
        (the answer's ``waypoints_passed`` counts the way points reached);
        ``neighbours``: 8 (the default) or 16 (with knight's moves), as for ``route``;
        ``slope_distance=True``: 3-D step lengths (the raster needs elevation).
        """
        return self._query(raster, "resistance", start, destination, crs,
                           time_step_s=time_step_s, max_speed_mps=max_speed_mps,
                           path=path, corner_cutting=corner_cutting, then=_points(then),
                           neighbours=neighbours, slope_distance=slope_distance)

    def route(self, raster, start, destination, max_speed_mps=None, crs=None,
              corner_cutting=None, format=None, alternatives=None, max_stretch=None,
              max_shared=None, corridor_cells=None, neighbours=None, slope_distance=None):
        """``POST /rasters/{raster}/route``: the least-cost route (``format="geojson"``;
        ``neighbours=16`` adds knight's moves).

        ``alternatives=k`` (1..5) adds ``alternatives``: up to k routes, cheapest first,
        within ``max_stretch`` of the optimum, sharing at most ``max_shared`` of length.
        """
        return self._query(raster, "route", start, destination, crs,
                           max_speed_mps=max_speed_mps, corner_cutting=corner_cutting,
                           format=format, neighbours=neighbours,
                           slope_distance=slope_distance,
                           **_alternatives(alternatives, max_stretch, max_shared,
                                           corridor_cells))

    def waypoints(self, raster, start, destination, epsilon_m=None, max_speed_mps=None,
                  crs=None, corner_cutting=None, format=None, alternatives=None,
                  max_stretch=None, max_shared=None, corridor_cells=None, neighbours=None,
                  slope_distance=None):
        """``POST /rasters/{raster}/waypoints``: the route's way points and its summary
        (``alternatives`` and ``neighbours`` as in :meth:`route`)."""
        return self._query(raster, "waypoints", start, destination, crs,
                           epsilon_m=epsilon_m, max_speed_mps=max_speed_mps,
                           corner_cutting=corner_cutting, format=format,
                           neighbours=neighbours, slope_distance=slope_distance,
                           **_alternatives(alternatives, max_stretch, max_shared,
                                           corridor_cells))

    def path_check(self, raster, waypoints, max_speed_mps, crs=None, corner_cutting=None,
                   epsilon_m=None, format=None):
        """``POST /rasters/{raster}/path/check``: each leg's straight passability, first
        NO-GO point, straight time, and the least-cost detour of a blocked leg."""
        body = {"waypoints": _points(waypoints), "max_speed_mps": max_speed_mps}
        options = {"crs": crs, "corner_cutting": corner_cutting, "epsilon_m": epsilon_m,
                   "format": format}
        for key, value in options.items():
            if value is not None:
                body[key] = value
        return self._call(_raster_path(raster) + "/path/check", body)

    def line(self, raster, start, destination, crs=None):
        """``POST /rasters/{raster}/line``: the straight line's cells and their resistance."""
        return self._query(raster, "line", start, destination, crs)

    def cost_distance(self, raster, sources, max_cost_m=None, corner_cutting=None,
                      output=None, crs=None):
        """``POST /rasters/{raster}/cost-distance``: the GeoTIFF's bytes.

        ``sources``: one or more points; ``output``: ``"cost"`` (float32 accumulated cost,
        the default) or ``"direction"`` (uint8 back-link codes, 1 = east clockwise to
        8 = north-east, 0 = source, 255 = unreached).
        """
        body = {"sources": [_point(p, "source") for p in sources]}
        _put(body, max_cost_m=max_cost_m, corner_cutting=corner_cutting, output=output,
             crs=crs)
        return self._call(_raster_path(raster) + "/cost-distance", body, tiff=True)

    def isochrone(self, raster, point, max_speed_mps, times_s, generalize_m=None,
                  corner_cutting=None, format=None, crs=None):
        """``POST /rasters/{raster}/isochrone``: a GeoJSON FeatureCollection (one polygon per
        budget in ``times_s``), or with ``format="geotiff"`` the travel-time GeoTIFF's bytes."""
        body = {"point": _point(point, "point"), "max_speed_mps": max_speed_mps,
                "times_s": list(times_s)}
        _put(body, generalize_m=generalize_m, corner_cutting=corner_cutting, format=format,
             crs=crs)
        return self._call(_raster_path(raster) + "/isochrone", body, tiff=format == "geotiff")
    # -- sight ---------------------------------------------------------------------------

    def viewshed(self, raster, observers, crs=None):
        """``POST /rasters/{raster}/viewshed``: what the observers see (a summary).

        ``observers``: points ``(x, y)`` or dicts ``{"point": (x, y), "eye_height_m": 2,
        "target_height_m": 2, "range_m": 3000}`` (omitted keys: the service's defaults).
        """
        body = {"observers": _observers(observers)}
        if crs is not None:
            body["crs"] = crs
        return self._call(_raster_path(raster) + "/viewshed", body)

    def concealed_route(self, raster, start, destination, observers, exposure_weight=None,
                        max_speed_mps=None, crs=None, corner_cutting=None,
                        slope_distance=None, epsilon_m=None, format=None):
        """``POST /rasters/{raster}/route/concealed``: the route minimising ``time +
        exposure_weight * exposed time``, with its exposed time and share (and, with
        ``epsilon_m``, its way points)."""
        return self._query(raster, "route/concealed", start, destination, crs,
                           observers=_observers(observers), exposure_weight=exposure_weight,
                           max_speed_mps=max_speed_mps, corner_cutting=corner_cutting,
                           slope_distance=slope_distance, epsilon_m=epsilon_m,
                           format=format)

    # -- HTTP ---------------------------------------------------------------------------

    def _query(self, raster, endpoint, start, destination, crs, **options):
        body = {"start": _point(start, "start"),
                "destination": _point(destination, "destination")}
        options["crs"] = crs
        for key, value in options.items():
            if value is not None:
                body[key] = value
        return self._call(_raster_path(raster) + "/" + endpoint, body)

    def _call(self, path, body=None, tiff=False):
        """Send one request; the decoded JSON answer (with ``tiff``: the GeoTIFF's bytes),
        or one of this module's errors."""
        url = self.url + path
        headers = {"Accept": "image/tiff, application/json" if tiff else "application/json",
                   "User-Agent": "costrasterkit-client/%s (Python %s)"
                                 % (__version__, sys.version.split()[0])}
        data = None
        if body is not None:
            data = json.dumps(body).encode("utf-8")
            headers["Content-Type"] = "application/json"
        where = "%s %s" % ("GET" if data is None else "POST", url)
        error = None  # raised after the except blocks, so Python 3 shows no chained trace
        try:
            response = self._opener.open(Request(url, data, headers), timeout=self.timeout)
            kind = response.info().get("Content-Type", "")
            raw = _read(response, where, url)
        except HTTPError as exc:
            error = self._refusal(exc, where, url)
        except URLError as exc:
            error = self._unreachable(exc.reason, where, url)
        except socket.timeout as exc:
            error = self._unreachable(exc, where, url)
        except HTTPException as exc:  # before socket.error: RemoteDisconnected is both
            error = BadResponse("the answer to %s is not valid HTTP or was cut short (%s: "
                                "%s)" % (where, type(exc).__name__, exc), url)
        except socket.error as exc:
            error = self._unreachable(exc, where, url)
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
        if getattr(reason, "errno", None) in _REFUSED:
            return ServiceUnavailable(
                "connection refused: no costrasterkit service is listening at %s (%s); %s"
                % (self.url, where, START_HINT), url)
        return ServiceUnavailable(
            "cannot reach the costrasterkit service at %s (%s): %s; is it running? %s"
            % (self.url, where, reason, START_HINT), url)

    def _refusal(self, exc, where, url):
        """An HTTP error status: the service's ``{"detail", "code"}`` as an APIError."""
        try:
            raw = _read(exc, where, url)
        except BadResponse as bad:
            return bad
        except (HTTPException, socket.error) as read_error:
            return BadResponse("HTTP %s from %s with an unreadable body (%s: %s)"
                               % (exc.code, where, type(read_error).__name__, read_error),
                               url, exc.code)
        answer, bad = _decode(raw, where, url, exc.code)
        if bad is not None:
            return bad
        if not (isinstance(answer, dict) and isinstance(answer.get("code"), _TEXT)
                and isinstance(answer.get("detail"), _TEXT)):
            return BadResponse("HTTP %s from %s, not a costrasterkit error body: %s"
                               % (exc.code, where, _excerpt(raw)), url, exc.code)
        cls = _ERROR_CLASSES.get(answer["code"], APIError)
        return cls(exc.code, answer["code"], answer["detail"], url, where)


def _put(body, **options):
    """Copy the options that are not ``None`` into ``body``."""
    for key, value in options.items():
        if value is not None:
            body[key] = value


def _read(response, where, url):
    """The whole body; BadResponse if it is shorter than its Content-Length said."""
    try:
        raw = response.read()
    finally:
        response.close()
    length = response.info().get("Content-Length")
    if length is not None and length.strip().isdigit() and len(raw) != int(length):
        # Python 3 raises IncompleteRead itself; Python 2 hands over what it got.
        raise BadResponse("the answer to %s was cut short: %d of %s bytes"
                          % (where, len(raw), length.strip()), url, response.getcode())
    return raw


def _decode(raw, where, url, status):
    """``(answer, None)``, or ``(None, BadResponse)`` if ``raw`` is not UTF-8 JSON."""
    try:
        return json.loads(raw.decode("utf-8")), None
    except ValueError:  # also UnicodeDecodeError and json's decode error
        return None, BadResponse("the answer to %s (HTTP %s) is not JSON: %s"
                                 % (where, status, _excerpt(raw)), url, status)


def _is_number(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _excerpt(raw, limit=200):
    text = raw[:limit].decode("utf-8", "replace")
    return repr(text) + (" ... (%d bytes)" % len(raw) if len(raw) > limit else "")


def _raster_path(name):
    if PY2 and isinstance(name, type(u"")):
        name = name.encode("utf-8")
    return "/rasters/" + quote(name if isinstance(name, _TEXT) else str(name), safe="")


def _point(point, what):
    """``(x, y)`` as a JSON list of floats (NumPy numbers included); the service checks it."""
    try:
        return [float(value) for value in point]
    except (TypeError, ValueError):
        pass
    raise TypeError("%s must be a pair of numbers such as (x, y), got %r" % (what, point))


def _points(points):
    """A list of ``(x, y)`` as JSON lists of floats (``None`` stays ``None``)."""
    if points is None:
        return None
    return [_point(p, "way point %d" % i) for i, p in enumerate(points)]


def _alternatives(alternatives, max_stretch, max_shared, corridor_cells):
    return {"alternatives": alternatives, "max_stretch": max_stretch,
            "max_shared": max_shared, "corridor_cells": corridor_cells}


# -- the thesis' interface --------------------------------------------------------------


class costRaster(object):  # the thesis' name
    """A raster on the service, as the thesis' ``costRaster(filename, maxCost, epsilon)``.

    ``filename``: the raster's name on the service, or a path whose stem is that name;
    ``maxCost``: must equal the service's ``max_cost`` for it (else ``MaxCostMismatch``);
    ``epsilon``: way-point tolerance in metres; ``coordinates``: ``"map"`` (x, y in the
    raster's CRS) or ``"pixel"`` (col, row). Contacts the service at once, so a wrong
    name, URL or max cost fails here rather than during the simulation.
    """

    def __init__(self, filename, maxCost, epsilon, url=None, timeout=None,
                 coordinates="map"):
        if not _is_number(maxCost):
            raise TypeError("maxCost must be a number (the raster's max cost), got %r"
                            % (maxCost,))
        _crs_of(coordinates)  # refuses anything but "map" and "pixel" before any request
        self.coordinates = coordinates
        self.client = Client(url, timeout)
        self.filename = filename
        name = filename if isinstance(filename, _TEXT) else str(filename)
        self.name = re.split(r"[\\/]", name)[-1].rsplit(".", 1)[0]  # a path's stem
        self.epsilon = epsilon
        self.info = self.client.raster(self.name)
        service_max = _field(self.info, "max_cost", self.client.url)
        if maxCost != service_max:
            raise MaxCostMismatch(
                "maxCost %s does not match raster %r on %s, whose max_cost is %s (from "
                "its GeoTIFF tag COSTRASTERKIT_MAX_COST, else 90); pass %s, or rebuild "
                "the raster" % (maxCost, self.name, self.client.url, service_max,
                                service_max), self.client.url)
        self.maxCost = service_max

    def __repr__(self):
        return "costRaster(%r, %r, %r, url=%r)" % (self.name, self.maxCost, self.epsilon,
                                                   self.client.url)

    def timesliceResistance(self, start, dest, time, unitRawSpeed, shpath=True,
                            coordinates=None):
        """Resistance in [0, 1] over one time step of ``time`` s at top speed
        ``unitRawSpeed`` m/s, along the least-cost path (``shpath``) or the straight line.
        """
        answer = self.client.resistance(
            self.name, start, dest, time, unitRawSpeed,
            path="least_cost" if shpath else "straight", crs=self._crs(coordinates))
        resistance = _field(answer, "resistance", self.client.url)
        if not _is_number(resistance) or not 0.0 <= resistance <= 1.0:
            raise BadResponse("the service answered resistance %r, not a number in [0, 1]"
                              % (resistance,), self.client.url)
        return float(resistance)

    def shortest_path_waypoints(self, start, dest, coordinates=None):
        """Way points ``[(x, y), ...]`` of the least-cost route, start and dest included."""
        crs = self._crs(coordinates)
        answer = self.client.waypoints(self.name, start, dest, epsilon_m=self.epsilon,
                                       crs=crs)
        return self._waypoints_of(answer, crs)

    def concealed_waypoints(self, start, dest, observers, exposureWeight=None,
                            coordinates=None):
        """Way points ``[(x, y), ...]`` of the route that keeps out of the observers'
        sight (minimising time + ``exposureWeight`` x exposed time), start and dest
        included. ``observers`` as for :meth:`Client.concealed_route`, in the same
        ``coordinates`` as the points."""
        crs = self._crs(coordinates)
        answer = self.client.concealed_route(self.name, start, dest, observers,
                                             exposure_weight=exposureWeight,
                                             epsilon_m=self.epsilon, crs=crs)
        return self._waypoints_of(answer, crs)

    def _waypoints_of(self, answer, crs):
        points = [(float(x), float(y)) for x, y in _field(answer, "waypoints", self.client.url)]
        if crs == "pixel":  # the service answers cell centres; it also knows their cells
            return [self._cell_of(point) for point in points]
        return points

    def alternative_routes(self, start, dest, k, coordinates=None):
        """Up to ``k`` good routes, cheapest first, each as way points ``[(x, y), ...]``
        (the first is :meth:`shortest_path_waypoints`); fewer if no more differ enough."""
        crs = self._crs(coordinates)
        answer = self.client.waypoints(self.name, start, dest, epsilon_m=self.epsilon,
                                       crs=crs, alternatives=k)
        routes = _field(answer, "alternatives", self.client.url) if k > 1 else [answer]
        found = []
        for route in routes:
            points = [(float(x), float(y))
                      for x, y in _field(route, "waypoints", self.client.url)]
            found.append([self._cell_of(p) for p in points] if crs == "pixel" else points)
        return found

    def check_path(self, waypoints, unitRawSpeed=1.0, coordinates=None):
        """The service's check of a path of way points (times at ``unitRawSpeed`` m/s):
        a dict with ``all_passable``, ``straight_time_s``, ``total_time_s`` and ``legs``,
        each with ``passable``, ``first_no_go`` and, if blocked, ``detour`` way points."""
        return self.client.path_check(self.name, waypoints, unitRawSpeed,
                                      crs=self._crs(coordinates), epsilon_m=self.epsilon)

    def _crs(self, coordinates):
        return _crs_of(coordinates or self.coordinates)

    def _cell_of(self, point):
        cell = _field(self.client.line(self.name, point, point), "start_cell", self.client.url)
        return (int(_field(cell, "col", self.client.url)),
                int(_field(cell, "row", self.client.url)))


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
            out.append(observer)
        else:
            out.append({"point": _point(observer, "observer %d" % i)})
    return out


def _crs_of(coordinates):
    """``"map"`` -> None (the raster's CRS), ``"pixel"`` -> ``"pixel"``."""
    if coordinates == "map":
        return None
    if coordinates == "pixel":
        return "pixel"
    raise ValueError("coordinates must be 'map' (x, y) or 'pixel' (col, row), got %r"
                     % (coordinates,))


def _field(answer, key, url):
    """``answer[key]``, or BadResponse if the service's answer lacks it."""
    if not isinstance(answer, dict) or key not in answer:
        raise BadResponse("the service at %s answered without %r: %s"
                          % (url, key, _excerpt(json.dumps(answer).encode("utf-8"))), url)
    return answer[key]
