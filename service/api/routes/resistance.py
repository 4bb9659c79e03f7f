"""``/rasters/{name}/resistance``: terrain resistance over one time step."""

from __future__ import annotations

from functools import partial
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Response

from service.api.deps import LimitsDep, PoolDep, RasterDep, RasterQueryDep, reject_unknown_query
from service.api.errors import error_responses
from service.api.fastjson import json_response
from service.api.routes.params import (
    CrsQ,
    CutQ,
    DestQ,
    NeighboursQ,
    SlopeQ,
    SnapMaxQ,
    SnapQ,
    StartQ,
    ends,
    points_of,
    snapping,
)
from service.api.routes.params import options as option_fields
from service.api.schemas.common import current_scenario
from service.api.schemas.resistance import ResistanceRequest, ResistanceResponse
from service.errors import (
    EndpointNoGo,
    InvalidInput,
    InvalidObjective,
    NoElevation,
    NoLayers,
    NoRoute,
    PointOutsideRaster,
    RequestTooLarge,
    SearchTooLarge,
    UnknownLayer,
    UnsupportedCombination,
)
from service.ops import resistance as ops

router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])

#: What the route-like endpoints may answer besides 200.
QUERY_ERRORS = error_responses(
    InvalidInput,
    PointOutsideRaster,
    EndpointNoGo,
    NoRoute,
    NoElevation,
    SearchTooLarge,
    UnsupportedCombination,
    RequestTooLarge,
    InvalidObjective,
    UnknownLayer,
    NoLayers,
)


@router.post(
    "/rasters/{name}/resistance",
    response_model=ResistanceResponse,
    responses=QUERY_ERRORS,
    summary="Terrain resistance over one time step",
)
async def post_resistance(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: ResistanceRequest
) -> Response:
    """Walk the least-cost (or straight) path for one time step.

    `resistance = 1 - speed_factor`, where `speed_factor = mean_speed / max_speed`:
    the simulator multiplies the unit's speed by `1 - resistance`. With `then` (the way
    points after `destination`) the step goes on along the next legs once a way point is
    reached; `waypoints_passed` counts the way points reached.
    """
    options = body.route_options()
    step = {
        "time_step_s": body.time_step_s,
        "max_speed_mps": body.max_speed_mps,
        "path": body.path,
        "crs": body.crs,
    }
    if body.then:  # several legs: always a job for the worker pool
        return _echo(
            await pool.run(
                partial(
                    ops.resistance_along,
                    raster,
                    body.start,
                    body.destination,
                    options,
                    limits,
                    then=body.then,
                    **step,
                )
            )
        )
    # A time step toward a destination already searched is answered from the reuse
    # cache in microseconds, right here; a step that needs a search goes to the bounded
    # worker pool so the event loop keeps serving others (503/504 apply there). The dict
    # is built from plain floats and ints: it leaves as JSON without a second validation.
    walk = partial(ops.resistance, raster, body.start, body.destination, options, limits, **step)
    try:
        result = walk(search=False)
    except ops.SearchNeeded:
        result = await pool.run(walk)
    return _echo(result)


def _echo(result: dict) -> Response:
    """The answer, with the scenario it ran on."""
    return json_response({**result, "scenario": current_scenario()})


@router.get(
    "/rasters/{name}/resistance",
    response_model=ResistanceResponse,
    responses=QUERY_ERRORS,
    summary="Resistance over one time step (query string)",
)
async def get_resistance(
    raster: RasterQueryDep,
    pool: PoolDep,
    limits: LimitsDep,
    start: StartQ,
    destination: DestQ,
    time_step_s: Annotated[float, Query(examples=[60.0])],
    max_speed_mps: Annotated[float, Query(examples=[4.0])],
    path: Literal["least_cost", "straight"] = "least_cost",
    crs: CrsQ = None,
    corner_cutting: CutQ = False,
    neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
    snap: SnapQ = False,
    snap_max_m: SnapMaxQ = None,
    then: Annotated[
        str | None, Query(description="way points after destination: x,y;x,y;...", max_length=2000)
    ] = None,
) -> Response:
    body = ResistanceRequest.model_validate(
        {
            **ends(start, destination, crs),
            "time_step_s": time_step_s,
            "max_speed_mps": max_speed_mps,
            "path": path,
            "then": points_of(then),
            **option_fields(corner_cutting, neighbours, slope_distance),
            **snapping(snap, snap_max_m),
        }
    )
    return await post_resistance(raster, pool, limits, body)
