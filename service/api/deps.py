"""Dependencies shared by the routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request

from service.rasters import CostRaster, Registry


def get_registry(request: Request) -> Registry:
    return request.app.state.registry


def get_raster(
    request: Request,
    name: Annotated[str, Path(description="raster name (file stem)", examples=["goteborg"],
                              max_length=128)],
) -> CostRaster:
    return get_registry(request).get(name)


RegistryDep = Annotated[Registry, Depends(get_registry)]
RasterDep = Annotated[CostRaster, Depends(get_raster)]
