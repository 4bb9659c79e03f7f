"""``GET /rasters`` and ``GET /rasters/{name}``: what is loaded."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request

from service.api.deps import RasterQueryDep, RegistryDep, reject_unknown_query
from service.api.errors import ErrorBody
from service.api.schemas.rasters import RasterInfo

router = APIRouter(tags=["rasters"], dependencies=[Depends(reject_unknown_query)])


@router.get("/rasters", response_model=list[RasterInfo], summary="All loaded rasters")
def list_rasters(request: Request, registry: RegistryDep) -> list[dict]:
    return [_info(request, raster) for raster in registry]


@router.get(
    "/rasters/{name}",
    response_model=RasterInfo,
    summary="One raster's metadata",
    responses={404: {"model": ErrorBody}},
)
def get_raster(request: Request, raster: RasterQueryDep) -> dict:
    return _info(request, raster)


def _info(request: Request, raster) -> dict:
    """Metadata, and per scenario how its landmark bounds and memory stand."""
    book = request.app.state.service.scenarios
    scenarios = {
        e.scenario: {
            "landmarks": e.derived.landmarks if e.derived else None,
            "cells_changed": e.derived.cells_changed if e.derived else 0,
            "bytes": e.derived.nbytes if e.derived else 0,
            "stale": e.stale,
        }
        for e in book.entries(raster.name)
    }
    return {**raster.metadata(), "scenarios": scenarios}
