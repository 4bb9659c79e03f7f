"""``GET /healthz``: alive, versions, loaded rasters."""

from __future__ import annotations

import platform

import numpy
import rasterio
from fastapi import APIRouter

from service import __version__
from service.api.deps import RegistryDep
from service.api.schemas.rasters import Health

router = APIRouter(tags=["service"])


@router.head("/healthz", include_in_schema=False)  # load balancers often probe with HEAD
@router.get("/healthz", response_model=Health, summary="Liveness and versions")
def healthz(registry: RegistryDep) -> dict:
    return {
        "status": "ok",
        "version": __version__,
        "rasters": registry.names(),
        "gdal": rasterio.__gdal_version__,
        "rasterio": rasterio.__version__,
        "numpy": numpy.__version__,
        "python": platform.python_version(),
    }
