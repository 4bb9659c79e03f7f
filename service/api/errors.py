"""Errors leave as ``{"detail", "code"}`` with the status of the one table, keyed by class.

:data:`STATUS` is the only place HTTP status codes are chosen: exception handlers answer
with it, and :func:`error_responses` writes each endpoint's OpenAPI error responses from
it, so the document lists exactly the statuses the service answers with.
"""

from __future__ import annotations

import logging
from collections import defaultdict

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field, ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from service.errors import (
    AdminDisabled,
    BatchTooLarge,
    CostDistanceTooLarge,
    CostRasterKitError,
    EndpointNoGo,
    InvalidInput,
    InvalidObjective,
    NoElevation,
    NoRoute,
    Overloaded,
    PointOutsideRaster,
    RasterLoadError,
    RasterNotFound,
    ReloadFailed,
    RequestTimeout,
    RequestTooLarge,
    ScenarioLimit,
    ScenarioNotFound,
    ScenarioStale,
    SearchTooLarge,
    Unauthorized,
    UnsupportedCombination,
)

log = logging.getLogger("costrasterkit")


class NotReady(CostRasterKitError):
    code = "not_ready"


class NoEndpoint(CostRasterKitError, LookupError):
    code = "not_found"


class MethodNotAllowed(CostRasterKitError):
    code = "method_not_allowed"


class InternalError(CostRasterKitError):
    code = "internal_error"


#: The only place HTTP status codes are chosen; a subclass takes its nearest entry.
STATUS: dict[type[CostRasterKitError], int] = {
    RasterNotFound: 404,
    NoEndpoint: 404,
    MethodNotAllowed: 405,
    PointOutsideRaster: 422,
    EndpointNoGo: 422,
    NoRoute: 422,
    InvalidInput: 422,
    UnsupportedCombination: 422,
    NoElevation: 422,
    InvalidObjective: 422,
    SearchTooLarge: 422,
    RequestTooLarge: 413,
    CostDistanceTooLarge: 413,
    BatchTooLarge: 413,
    Unauthorized: 401,
    AdminDisabled: 403,
    ReloadFailed: 409,
    ScenarioNotFound: 404,
    ScenarioStale: 409,
    ScenarioLimit: 413,
    Overloaded: 503,
    NotReady: 503,
    RequestTimeout: 504,
    RasterLoadError: 500,
    InternalError: 500,
}

#: What every endpoint that runs on the worker pool may also answer.
POOL_ERRORS = (Overloaded, RequestTimeout)
_NOTES = {Overloaded: "overloaded (with Retry-After)"}


class ErrorBody(BaseModel):
    detail: str = Field(description="what was wrong, with the offending value")
    code: str = Field(description="stable machine-readable error code")


def status_of(error: type[CostRasterKitError] | CostRasterKitError) -> int:
    """The HTTP status of an error class (or instance): its own entry or its nearest base's."""
    cls = error if isinstance(error, type) else type(error)
    for base in cls.__mro__:
        if base in STATUS:
            return STATUS[base]  # type: ignore[index]
    return 500


def error_response(error: CostRasterKitError, headers: dict | None = None) -> JSONResponse:
    """The one error body with the table's status."""
    return JSONResponse(
        {"detail": error.detail, "code": error.code}, status_code=status_of(error), headers=headers
    )


def error_responses(
    *errors: type[CostRasterKitError], pool: bool = True, raster: bool = True
) -> dict[int | str, dict]:
    """OpenAPI ``responses`` for the errors an endpoint may raise, grouped by the table's
    status, each described by its codes; the worker pool's and raster_not_found unless
    ``pool`` / ``raster`` is false."""
    listed = [*errors, *(POOL_ERRORS if pool else ()), *((RasterNotFound,) if raster else ())]
    codes: dict[int, list[str]] = defaultdict(list)
    for cls in listed:
        note = _NOTES.get(cls, cls.code)
        if note not in codes[status_of(cls)]:
            codes[status_of(cls)].append(note)
    return {
        status: {"model": ErrorBody, "description": ", ".join(notes)}
        for status, notes in sorted(codes.items())
    }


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


#: What follows ``/rasters/{name}`` in an endpoint's path (longest first).
_ENDPOINTS = (
    "/resistance/batch",
    "/route/concealed",
    "/path/check",
    "/cost-distance",
    "/viewshed.tif",
    "/preview.png",
    "/resistance",
    "/waypoints",
    "/isochrone",
    "/viewshed",
    "/route",
    "/line",
)


def _not_found(request: Request) -> CostRasterKitError:
    """404 under /rasters/ for a name that is not loaded says so; otherwise no endpoint."""
    path = request.url.path
    if path.startswith("/rasters/"):
        name = path[len("/rasters/") :]
        for suffix in _ENDPOINTS:
            name = name.removesuffix(suffix)
        state = getattr(request.app.state, "service", None)
        registry = None if state is None else state.registry
        if registry is not None and name.split("/")[0] not in registry.names():
            known = ", ".join(registry.names()) or "none"
            return RasterNotFound(f"no raster named {name!r}; loaded rasters: {known}")
    return NoEndpoint(f"no endpoint {request.method} {path}; see /docs")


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
            response = error_response(InternalError("internal error; the server log has details"))
            await response(scope, receive, send)


def install(app: FastAPI) -> None:
    """Register the handlers on ``app``."""

    @app.exception_handler(CostRasterKitError)
    async def _domain(request: Request, exc: CostRasterKitError) -> JSONResponse:
        retry = getattr(exc, "retry_after_s", None)
        headers = None if retry is None else {"retry-after": str(retry)}
        return error_response(exc, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return error_response(InvalidInput(describe_validation(exc.errors())))

    @app.exception_handler(ValidationError)
    async def _pydantic(request: Request, exc: ValidationError) -> JSONResponse:
        return error_response(InvalidInput(describe_validation(exc.errors())))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        error: CostRasterKitError
        if exc.status_code == 400:  # FastAPI could not decode the body at all
            error = InvalidInput(
                "the request body could not be read as JSON; send UTF-8 "
                "JSON with content-type application/json"
            )
        elif exc.status_code == 404:
            error = _not_found(request)
        elif exc.status_code == 405:
            allowed = (exc.headers or {}).get("Allow", "")
            detail = f"method {request.method} is not allowed on {request.url.path}"
            error = MethodNotAllowed(detail + (f"; allowed: {allowed}" if allowed else ""))
        elif exc.status_code == 413:
            error = RequestTooLarge(
                exc.detail if isinstance(exc.detail, str) else "request too large"
            )
        else:
            detail = exc.detail if isinstance(exc.detail, str) else "request refused"
            return JSONResponse(
                {"detail": detail, "code": "http_error"},
                status_code=exc.status_code,
                headers=exc.headers,
            )
        response = error_response(error)
        for key, value in (exc.headers or {}).items():
            response.headers[key] = value
        return response

    app.add_middleware(CatchUnexpected)
