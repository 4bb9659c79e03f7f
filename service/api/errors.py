"""Exception handlers: every error leaves as ``{"detail", "code"}`` with its status."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from service.errors import CostRasterKitError, InvalidInput, http_status

log = logging.getLogger("costrasterkit")

_HTTP_CODES = {404: "not_found", 405: "method_not_allowed", 413: "request_too_large"}


def error_response(code: str, detail: str, headers: dict | None = None) -> JSONResponse:
    return JSONResponse({"detail": detail, "code": code}, status_code=http_status(code),
                        headers=headers)


def describe_validation(errors) -> str:
    """One sentence per pydantic error: where, what was wrong, what was given."""
    parts = []
    for err in errors:
        kind = err.get("type", "")
        if kind == "json_invalid":
            reason = (err.get("ctx") or {}).get("error", "malformed")
            where = err.get("loc", ("body", 0))[-1]
            parts.append(f"the request body is not valid JSON ({reason} at character {where})")
            continue
        loc = ".".join(str(p) for p in err.get("loc", ()) if p not in ("body", "query"))
        msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
        given = err.get("input")
        text = f"{loc or 'request body'}: {msg}"
        scalar = given is not None and not isinstance(given, dict | list)
        if scalar and kind not in ("missing", "value_error"):
            text += f" (got {given!r})"
        parts.append(text)
    return "; ".join(parts) or "invalid request"


def _not_found(request: Request) -> tuple[str, str]:
    """404 under /rasters/ for a name that is not loaded says so; otherwise no endpoint."""
    path = request.url.path
    if path.startswith("/rasters/"):
        name = path[len("/rasters/"):]
        for suffix in ("/resistance/batch", "/resistance", "/route", "/waypoints", "/line",
                       "/preview.png"):
            name = name.removesuffix(suffix)
        state = getattr(request.app.state, "service", None)
        registry = None if state is None else state.registry
        if registry is not None and name.split("/")[0] not in registry.names():
            known = ", ".join(registry.names()) or "none"
            return "raster_not_found", f"no raster named {name!r}; loaded rasters: {known}"
    return "not_found", f"no endpoint {request.method} {path}; see /docs"


class CatchUnexpected:
    """ASGI middleware: an unexpected exception becomes a 500 in the one error shape.

    Starlette's own handler for ``Exception`` re-raises after answering, which makes
    uvicorn drop the keep-alive connection; this one answers and keeps serving.
    """

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception:
            log.exception("unhandled error on %s %s", scope.get("method"), scope.get("path"))
            if started:
                raise
            response = error_response("internal_error",
                                      "internal error; the server log has details")
            await response(scope, receive, send)


def install(app: FastAPI) -> None:
    """Register the handlers on ``app``."""

    @app.exception_handler(CostRasterKitError)
    async def _domain(request: Request, exc: CostRasterKitError) -> JSONResponse:
        retry = getattr(exc, "retry_after_s", None)
        headers = None if retry is None else {"retry-after": str(retry)}
        return error_response(exc.code, exc.detail, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return error_response(InvalidInput.code, describe_validation(exc.errors()))

    @app.exception_handler(ValidationError)
    async def _pydantic(request: Request, exc: ValidationError) -> JSONResponse:
        return error_response(InvalidInput.code, describe_validation(exc.errors()))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400:  # FastAPI could not decode the body at all
            return error_response(InvalidInput.code, "the request body could not be read as "
                                  "JSON; send UTF-8 JSON with content-type application/json")
        code = _HTTP_CODES.get(exc.status_code, "http_error")
        detail = exc.detail if isinstance(exc.detail, str) else "request refused"
        if exc.status_code == 404:
            code, detail = _not_found(request)
        elif exc.status_code == 405:
            allowed = (exc.headers or {}).get("Allow", "")
            detail = f"method {request.method} is not allowed on {request.url.path}"
            detail += f"; allowed: {allowed}" if allowed else ""
        response = JSONResponse({"detail": detail, "code": code}, status_code=exc.status_code)
        for key, value in (exc.headers or {}).items():
            response.headers[key] = value
        return response

    app.add_middleware(CatchUnexpected)
