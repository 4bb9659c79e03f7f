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
        loc = ".".join(str(p) for p in err.get("loc", ()) if p not in ("body", "query"))
        msg = err.get("msg", "invalid")
        given = err.get("input")
        text = f"{loc or 'request'}: {msg}"
        scalar = given is not None and not isinstance(given, dict | list)
        if scalar and err.get("type") != "missing":
            text += f" (got {given!r})"
        parts.append(text)
    return "; ".join(parts) or "invalid request"


def install(app: FastAPI) -> None:
    """Register the handlers on ``app``."""

    @app.exception_handler(CostRasterKitError)
    async def _domain(request: Request, exc: CostRasterKitError) -> JSONResponse:
        return error_response(exc.code, exc.detail)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return error_response(InvalidInput.code, describe_validation(exc.errors()))

    @app.exception_handler(ValidationError)
    async def _pydantic(request: Request, exc: ValidationError) -> JSONResponse:
        return error_response(InvalidInput.code, describe_validation(exc.errors()))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = _HTTP_CODES.get(exc.status_code, "http_error")
        detail = exc.detail if isinstance(exc.detail, str) else "request refused"
        if exc.status_code == 404:
            detail = f"no endpoint {request.method} {request.url.path}; see /docs"
        response = JSONResponse({"detail": detail, "code": code}, status_code=exc.status_code)
        for key, value in (exc.headers or {}).items():
            response.headers[key] = value
        return response

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return error_response("internal_error", "internal error; the server log has details")
