"""``GET /rasters`` and ``GET /rasters/{name}``: what is loaded."""

from __future__ import annotations

from fastapi import APIRouter

from service.api.deps import RasterDep, RegistryDep
from service.api.schemas import ErrorBody, RasterInfo

router = APIRouter(tags=["rasters"])


@router.get("/rasters", response_model=list[RasterInfo], summary="All loaded rasters")
def list_rasters(registry: RegistryDep) -> list[dict]:
    return [raster.metadata() for raster in registry]


@router.get("/rasters/{name}", response_model=RasterInfo, summary="One raster's metadata",
            responses={404: {"model": ErrorBody}})
def get_raster(raster: RasterDep) -> dict:
    return raster.metadata()
