"""``GET /readyz`` and ``POST /admin/reload``."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, Depends, Request
from fastapi.responses import JSONResponse

from service.api.errors import ErrorBody, NotReady, error_response
from service.api.middleware import token_matches
from service.errors import AdminDisabled, Unauthorized
from service.raster.memory import CostRaster

router = APIRouter(tags=["service"])


def _describe(state) -> dict:
    last = state.last_reload
    return {
        "rasters": state.registry.names(),
        "preprocessing": {
            r.name: r.router.stats()["preprocessing"]["state"]
            for r in state.registry
            if isinstance(r, CostRaster)
        },
        "skipped": state.registry.problems,
        "on_bad_raster": state.settings.on_bad_raster,
        "last_reload": None
        if last.at is None
        else {"at": last.at, "ok": last.ok, "detail": last.detail},
    }


@router.get(
    "/readyz",
    summary="Readiness: rasters loaded and what was left out",
    responses={503: {"model": ErrorBody}},
)
def readyz(request: Request):
    state = getattr(request.app.state, "service", None)
    if state is None or len(state.registry) == 0:
        return error_response(NotReady("the rasters are not loaded yet"))
    if not state.warm.is_set():
        return error_response(NotReady("warming up: the numba kernels are being compiled"))
    return {"status": "ready", **_describe(state)}


def require_admin(request: Request) -> None:
    """Admin endpoints always need the token; without one configured they are off."""
    token = request.app.state.settings.token
    if token is None:
        raise AdminDisabled("admin endpoints are disabled: set COSTRASTERKIT_TOKEN to use them")
    if not token_matches(request.headers.get("authorization"), token.get_secret_value().encode()):
        raise Unauthorized("admin endpoints need 'Authorization: Bearer <token>'")


@router.post(
    "/admin/reload",
    summary="Reload the raster folder (atomic swap)",
    dependencies=[Depends(require_admin)],
    responses={401: {"model": ErrorBody}, 403: {"model": ErrorBody}, 409: {"model": ErrorBody}},
)
async def reload(request: Request) -> JSONResponse:
    """Read the folder again; on success swap it in whole, on failure keep the old set."""
    state = request.app.state.service
    if state.reloader is not None:  # one of several workers: the supervisor reloads all
        body = await asyncio.to_thread(state.reloader)
        return JSONResponse({"status": "reloaded", **body})
    await asyncio.to_thread(state.reload)
    return JSONResponse({"status": "reloaded", **_describe(state)})
