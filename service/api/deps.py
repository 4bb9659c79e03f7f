"""Dependencies shared by the routers."""

from __future__ import annotations

import re
from typing import Annotated

from fastapi import Depends, Path, Query, Request

from service.api.pool import WorkerPool
from service.api.schemas.common import CURRENT_SCENARIO, ID_PATTERN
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


NameP = Annotated[
    str, Path(description="raster name (file stem)", examples=["goteborg"], max_length=128)
]
_ID = re.compile(ID_PATTERN)


ScenarioQ = Annotated[
    str | None,
    Query(
        description="answer on this scenario of the raster (its obstacles applied)", max_length=64
    ),
]


async def get_raster(request: Request, name: NameP) -> AnyRaster:
    """The raster a POST runs on: the one loaded, or the changed copy of the scenario its
    JSON body names.

    Resolved here, in the HTTP layer, so the operations never know scenarios exist. The
    body was parsed (and cached) by the framework already: reading it again costs
    nothing, and the request model still validates the field.
    """
    return _resolve(request, name, await _body_scenario(request))


async def get_raster_query(request: Request, name: NameP, scenario: ScenarioQ = None) -> AnyRaster:
    """The raster a GET runs on: as :func:`get_raster`, the scenario from the query."""
    return _resolve(request, name, scenario)


def _resolve(request: Request, name: str, scenario) -> AnyRaster:
    state = request.app.state.service
    raster = state.registry.get(name)
    CURRENT_SCENARIO.set(scenario if isinstance(scenario, str) else None)
    if scenario is None:
        return raster
    if not isinstance(scenario, str) or not _ID.match(scenario):
        raise InvalidInput(f"scenario {scenario!r} is not an id matching {ID_PATTERN}")
    return state.scenarios.resolve(name, scenario)


async def _body_scenario(request: Request):
    try:
        body = await request.json()
    except ValueError:  # not JSON: the body's own validation reports it
        return None
    return body.get("scenario") if isinstance(body, dict) else None


RegistryDep = Annotated[Registry, Depends(get_registry)]
RasterDep = Annotated[AnyRaster, Depends(get_raster)]
RasterQueryDep = Annotated[AnyRaster, Depends(get_raster_query)]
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
