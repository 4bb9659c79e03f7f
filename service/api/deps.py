"""Dependencies shared by the routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request

from service.api.pool import WorkerPool
from service.errors import InvalidInput
from service.ops.options import Limits
from service.raster.files import AnyRaster
from service.raster.registry import Registry


# Async on purpose: plain lookups, and FastAPI would otherwise run each sync
# dependency through the thread pool (a measurable share of a cheap request).
async def get_registry(request: Request) -> Registry:
    """The registry in service when the request arrived (reloads swap it whole)."""
    return request.app.state.service.registry


async def get_pool(request: Request) -> WorkerPool:
    return request.app.state.pool


async def get_limits(request: Request) -> Limits:
    """What one request may cost (from the settings, once)."""
    return request.app.state.service.limits


async def get_raster(
    request: Request,
    name: Annotated[
        str, Path(description="raster name (file stem)", examples=["goteborg"], max_length=128)
    ],
) -> AnyRaster:
    return request.app.state.service.registry.get(name)


RegistryDep = Annotated[Registry, Depends(get_registry)]
RasterDep = Annotated[AnyRaster, Depends(get_raster)]
PoolDep = Annotated[WorkerPool, Depends(get_pool)]
LimitsDep = Annotated[Limits, Depends(get_limits)]


async def reject_unknown_query(request: Request) -> None:
    """A query parameter the endpoint does not take is an error, as an unknown body field is.

    Async, as the other dependencies: a sync one would cost every request a thread hop.
    """
    route = request.scope.get("route")
    if route is None or not request.query_params:
        return
    allowed = set(_query_names(route.dependant))
    unknown = sorted(set(request.query_params) - allowed)
    if unknown:
        raise InvalidInput(
            f"unknown query parameter(s) {', '.join(unknown)}; this endpoint takes: "
            f"{', '.join(sorted(allowed)) or 'none'}"
        )


def _query_names(dependant):
    """Query parameter names of a route and its sub-dependencies."""
    for param in dependant.query_params:
        yield param.alias
    for sub in dependant.dependencies:
        yield from _query_names(sub)
