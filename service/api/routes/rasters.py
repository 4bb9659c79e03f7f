"""``GET /rasters`` and ``GET /rasters/{name}``: what is loaded."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from service.api.deps import RasterDep, RegistryDep, reject_unknown_query
from service.api.errors import ErrorBody
from service.api.schemas.rasters import RasterInfo

router = APIRouter(tags=["rasters"], dependencies=[Depends(reject_unknown_query)])


@router.get("/rasters", response_model=list[RasterInfo], summary="All loaded rasters")
def list_rasters(registry: RegistryDep) -> list[dict]:
    return [raster.metadata() for raster in registry]


@router.get(
    "/rasters/{name}",
    response_model=RasterInfo,
    summary="One raster's metadata",
    responses={404: {"model": ErrorBody}},
)
def get_raster(raster: RasterDep) -> dict:
    return raster.metadata()
