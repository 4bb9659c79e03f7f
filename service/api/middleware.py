"""ASGI middleware: request IDs, access log and metrics, body size limit, bearer token.

Written as plain ASGI callables (no BaseHTTPMiddleware) so each costs a few function
calls per request and never buffers a response.
"""

from __future__ import annotations

import hmac
import json
import logging
import os
import re
import time
from json.encoder import encode_basestring_ascii
from typing import Any

from service.api.errors import error_response
from service.errors import RequestTooLarge, Unauthorized

access_log = logging.getLogger("costrasterkit.access")

_REQUEST_ID = re.compile(r"^[A-Za-z0-9._:-]{1,128}$")
#: Paths that need no token even when one is set: liveness, and pages and documents that
#: hold no data (the map page and the API docs ask for the token themselves).
OPEN_PATHS = frozenset(
    {"/healthz", "/", "/map", "/docs", "/docs/oauth2-redirect", "/redoc", "/openapi.json"}
)
OPEN_PREFIXES = ("/static/",)


def _header(scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", ()):
        if key == name:
            return value.decode("latin-1")
    return None


class RequestContext:
    """Request ID in and out (``X-Request-ID``), one access-log line, request metrics."""

    def __init__(self, app, metrics=None, log_requests: bool = True) -> None:
        self.app = app
        self.metrics = metrics
        self.log_requests = log_requests

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        given = _header(scope, b"x-request-id")
        request_id = given if given and _REQUEST_ID.match(given) else new_request_id()
        scope.setdefault("state", {})["request_id"] = request_id
        started = time.perf_counter()
        seen: dict[str, Any] = {"status": 500, "code": None}

        async def send_with_id(message) -> None:
            if message["type"] == "http.response.start":
                seen["status"] = message["status"]
                message["headers"] = [
                    *message.get("headers", ()),
                    (b"x-request-id", request_id.encode()),
                    (b"x-costrasterkit-worker", str(os.getpid()).encode()),
                ]
            elif message["type"] == "http.response.body" and seen["status"] >= 400:
                seen["code"] = seen["code"] or _error_code(message.get("body", b""))
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            self._record(scope, request_id, seen, time.perf_counter() - started)

    def _record(self, scope, request_id, seen, seconds) -> None:
        route = scope.get("route")
        endpoint = getattr(route, "path", None) or "unmatched"
        if self.metrics is not None:
            self.metrics.observe(scope["method"], endpoint, seen["status"], seconds)
        if self.log_requests and access_log.isEnabledFor(logging.INFO):
            client = scope.get("client") or ("", 0)
            line = access_line(
                request_id,
                scope["method"],
                scope["path"],
                endpoint,
                seen["status"],
                seen["code"],
                round(seconds * 1000, 3),
                client[0],
            )
            # What ``access_log.info(line)`` does, less the walk up the stack for the
            # caller's file and line (a third of its cost; the line names its endpoint).
            access_log.handle(
                logging.LogRecord(access_log.name, logging.INFO, __file__, 0, line, None, None)
            )


def access_line(request_id, method, path, endpoint, status, code, latency_ms, client) -> str:
    """The access-log JSON object exactly as ``json.dumps(..., separators=(",", ":"))``
    writes it (tests/test_fastlane.py holds them equal), at a third of its cost: each
    string is quoted by the function ``json.dumps`` itself uses, and nothing else is built."""
    q = _quoted
    return (
        f'{{"request_id":{q(request_id)},"method":{q(method)},"path":{q(path)},'
        f'"endpoint":{q(endpoint)},"status":{int(status)},"code":{q(code)},'
        f'"latency_ms":{float(latency_ms)!r},"client":{q(client)}}}'
    )


def _quoted(value) -> str:
    if type(value) is str:
        return encode_basestring_ascii(value)
    return json.dumps(value)  # None, and anything unexpected


def new_request_id() -> str:
    """A random version-4 UUID as 32 hex digits (``uuid.uuid4().hex``, without the
    ``UUID`` object)."""
    b = bytearray(os.urandom(16))
    b[6] = (b[6] & 0x0F) | 0x40
    b[8] = (b[8] & 0x3F) | 0x80
    return b.hex()


def _error_code(body: bytes) -> str | None:
    try:
        return json.loads(body).get("code")
    except (ValueError, AttributeError):
        return None


class BodyLimit:
    """Refuse a request body larger than ``max_bytes`` with 413, before the app reads it."""

    def __init__(self, app, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        declared = _header(scope, b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._refuse(scope, receive, send, int(declared))
            return
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await self._refuse(scope, receive, send, size)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _refuse(self, scope, receive, send, size: int) -> None:
        response = error_response(
            RequestTooLarge(
                f"request body of {size} bytes or more exceeds the limit of "
                f"{self.max_bytes} bytes (COSTRASTERKIT_MAX_BODY_BYTES)"
            ),
            headers={"connection": "close"},
        )
        await response(scope, receive, send)


class BearerAuth:
    """With a token set, every path but :data:`OPEN_PATHS` needs ``Authorization: Bearer``."""

    def __init__(self, app, token: str) -> None:
        self.app = app
        self.token = token.encode()

    async def __call__(self, scope, receive, send) -> None:
        path = scope.get("path", "")
        if (
            scope["type"] != "http"
            or path in OPEN_PATHS
            or path.startswith(OPEN_PREFIXES)
            or self.allowed(scope)
        ):
            await self.app(scope, receive, send)
            return
        given = _header(scope, b"authorization")
        detail = (
            "this service needs a bearer token: send 'Authorization: Bearer <token>'"
            if not given
            else "the bearer token is not valid"
        )
        response = error_response(Unauthorized(detail), headers={"www-authenticate": "Bearer"})
        await response(scope, receive, send)

    def allowed(self, scope) -> bool:
        return token_matches(_header(scope, b"authorization"), self.token)


def token_matches(header: str | None, token: bytes) -> bool:
    """Constant-time check of an ``Authorization: Bearer <token>`` header."""
    if not header or not header.lower().startswith("bearer "):
        return False
    return hmac.compare_digest(header[7:].strip().encode(), token)
