"""Dependencies shared by the routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request

from service.rasters import CostRaster, Registry


# Both are async on purpose: a plain dict lookup, and FastAPI would otherwise run each
# sync dependency through the thread pool (a measurable share of a cheap request).
async def get_registry(request: Request) -> Registry:
    return request.app.state.registry


async def get_raster(
    request: Request,
    name: Annotated[str, Path(description="raster name (file stem)", examples=["goteborg"],
                              max_length=128)],
) -> CostRaster:
    return request.app.state.registry.get(name)


RegistryDep = Annotated[Registry, Depends(get_registry)]
RasterDep = Annotated[CostRaster, Depends(get_raster)]
