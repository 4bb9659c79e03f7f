"""The fast lane: a simulator's time step answered without FastAPI's routing and
dependency solving, when nothing about it needs them.

Most requests a running simulation sends are one shape: ``POST
/rasters/{name}/resistance``, a JSON body with no ``then``, toward a destination whose
search tree the raster already holds. FastAPI spends more on such a request (matching
the path among forty routes, solving four dependencies, building a ``Request``) than the
walk itself costs. This ASGI middleware, innermost of ours, answers exactly that case
with the same parts the route uses: the same ``ResistanceRequest`` validation (on the
bytes in one call, ``model_validate_json``, where FastAPI runs ``json.loads`` and then
validates; ``tests/api/test_fastlane_parse.py`` holds the two equal wherever the first
accepts), the same registry lookup, the same ``ops.resistance(search=False)`` and the
same serialiser. Any doubt (a query string,
another content type, a body that does not validate, an unknown raster, ``then``, a
step that needs a search, any domain error) hands the request, body intact, to the app
behind, so every answer but the common one comes from the route itself.
``tests/api/test_fastlane.py`` holds the two equal, byte for byte.
"""

from __future__ import annotations

import pydantic_core
from pydantic import ValidationError

from service.api.schemas.resistance import ResistanceRequest
from service.errors import CostRasterKitError
from service.ops import resistance as ops

PREFIX, SUFFIX = "/rasters/", "/resistance"
#: The route's own limit on the raster name (``deps.get_raster``).
MAX_NAME = 128
_JSON = b"application/json"
_HEADERS_TAIL = (b"content-type", _JSON)


def standing_in_for(router):
    """The route of ``router`` the fast lane answers for: ``POST /rasters/{name}/resistance``."""
    return next(
        r for r in router.routes if r.path == PREFIX + "{name}" + SUFFIX and "POST" in r.methods
    )


class ResistanceFastLane:
    """ASGI middleware answering the common single time step itself (see the module)."""

    def __init__(self, app, route) -> None:
        self.app = app
        self.route = route  # the APIRoute it stands in for (the access log names it)
        self.answered = 0

    async def __call__(self, scope, receive, send) -> None:
        name = self._candidate(scope)
        if name is None:
            await self.app(scope, receive, send)
            return
        chunks, more = [], True
        while more:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            chunks.append(message.get("body", b""))
            more = message.get("more_body", False)
        raw = b"".join(chunks)
        content = self._answer(scope, name, raw)
        if content is None:
            await self.app(scope, _replay(raw, receive), send)
            return
        self.answered += 1
        scope["route"] = self.route
        scope["path_params"] = {"name": name}
        await send(
            {
                "type": "http.response.start",
                "status": 200,
                "headers": [(b"content-length", str(len(content)).encode()), _HEADERS_TAIL],
            }
        )
        await send({"type": "http.response.body", "body": content})

    @staticmethod
    def _candidate(scope) -> str | None:
        """The raster name if the request has the fast lane's shape, else None."""
        if scope["type"] != "http" or scope["method"] != "POST" or scope.get("query_string"):
            return None
        path = scope["path"]
        if not (path.startswith(PREFIX) and path.endswith(SUFFIX)) or scope.get("root_path"):
            return None
        name = path[len(PREFIX) : -len(SUFFIX)]
        if not name or "/" in name or len(name) > MAX_NAME:
            return None
        for key, value in scope["headers"]:
            if key == b"content-type":
                return name if value.lower() == _JSON else None
        return None

    @staticmethod
    def _answer(scope, name: str, raw: bytes) -> bytes | None:
        """The 200 body, or None when the route must answer."""
        try:  # bytes to a request in one call (tests/api/test_fastlane_parse.py: what it
            # accepts, the route's json.loads and model_validate read the same)
            body = ResistanceRequest.model_validate_json(raw)
        except (ValueError, RecursionError, ValidationError):  # and JSON/Unicode errors
            return None
        if body.then or body.scenario is not None:  # legs and scenarios: the route's work
            return None
        try:
            raster = scope["app"].state.service.registry.get(name)
            result = ops.resistance(
                raster,
                body.start,
                body.destination,
                body.route_options(),
                scope["app"].state.service.limits,
                time_step_s=body.time_step_s,
                max_speed_mps=body.max_speed_mps,
                path=body.path,
                crs=body.crs,
                search=False,
            )
        except (ops.SearchNeeded, CostRasterKitError):
            return None
        return pydantic_core.to_json({**result, "scenario": None})  # as the route echoes it


def _replay(body: bytes, receive):
    """A ``receive`` that gives ``body`` once, then whatever the connection says next."""
    replayed = False

    async def replay():
        nonlocal replayed
        if not replayed:
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay
