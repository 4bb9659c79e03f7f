"""``/rasters/{name}/route`` and ``/waypoints``: POST with JSON, GET with a query string."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Response

from service.api.deps import LimitsDep, PoolDep, RasterDep, RasterQueryDep, reject_unknown_query
from service.api.routes.params import (
    AltQ,
    CorridorQ,
    CrsQ,
    CutQ,
    DestQ,
    FormatQ,
    NeighboursQ,
    SharedQ,
    SlopeQ,
    SnapMaxQ,
    SnapQ,
    SpeedQ,
    StartQ,
    StretchQ,
    ends,
    options,
    snapping,
)
from service.api.routes.params import alternatives as alternative_fields
from service.api.routes.pictures import PNG_RESPONSE, route_picture
from service.api.routes.resistance import QUERY_ERRORS
from service.api.schemas.common import RouteFeature, with_scenario
from service.api.schemas.route import (
    RouteAlternativesResponse,
    RouteFeatureCollection,
    RouteRequest,
    RouteResponse,
    WaypointsAlternativesResponse,
    WaypointsRequest,
    WaypointsResponse,
)
from service.errors import UnsupportedCombination
from service.ops import route as ops

router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])

ROUTE_MODELS = RouteAlternativesResponse | RouteResponse | RouteFeature | RouteFeatureCollection
WAYPOINT_MODELS = (
    WaypointsAlternativesResponse | WaypointsResponse | RouteFeature | RouteFeatureCollection
)


async def _answer(
    raster, pool, limits, body: RouteRequest, epsilon_m: float | None
) -> dict | Response:
    options = body.route_options()
    if body.format == "png":
        if options.alternatives.count > 1:
            raise UnsupportedCombination(
                "alternatives > 1 cannot be drawn as png; ask for json or geojson"
            )
        return await route_picture(raster, pool, limits, body, epsilon_m)
    return with_scenario(
        await pool.run(
            ops.route,
            raster,
            body.start,
            body.destination,
            options,
            limits,
            crs=body.crs,
            max_speed_mps=body.max_speed_mps,
            epsilon_m=epsilon_m,
            geojson=body.format == "geojson",
        )
    )


@router.post(
    "/rasters/{name}/route",
    response_model=ROUTE_MODELS,
    responses={**QUERY_ERRORS, **PNG_RESPONSE},
    summary="Least-cost route",
)
async def post_route(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: RouteRequest
) -> dict | Response:
    """The optimal route; `format: geojson` gives a GeoJSON Feature (lon/lat),
    `format: png` a picture of it over the raster. `alternatives: k` adds up to k routes
    (the optimum first) within `max_stretch` of the optimum that share at most
    `max_shared` of their length; geojson is then a FeatureCollection. Every option
    (neighbours, corner cutting, slope distance) applies to every route listed."""
    return await _answer(raster, pool, limits, body, None)


@router.get(
    "/rasters/{name}/route",
    response_model=ROUTE_MODELS,
    responses={**QUERY_ERRORS, **PNG_RESPONSE},
    summary="Least-cost route (query string)",
)
async def get_route(
    raster: RasterQueryDep,
    pool: PoolDep,
    limits: LimitsDep,
    start: StartQ,
    destination: DestQ,
    max_speed_mps: SpeedQ = None,
    crs: CrsQ = None,
    corner_cutting: CutQ = False,
    format: FormatQ = "json",
    alternatives: AltQ = 1,
    max_stretch: StretchQ = 1.3,
    max_shared: SharedQ = 0.5,
    corridor_cells: CorridorQ = 3,
    neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
    snap: SnapQ = False,
    snap_max_m: SnapMaxQ = None,
) -> dict | Response:
    body = RouteRequest.model_validate(
        {
            **ends(start, destination, crs),
            "max_speed_mps": max_speed_mps,
            "format": format,
            **options(corner_cutting, neighbours, slope_distance),
            **snapping(snap, snap_max_m),
            **alternative_fields(alternatives, max_stretch, max_shared, corridor_cells),
        }
    )
    return await post_route(raster, pool, limits, body)


@router.post(
    "/rasters/{name}/waypoints",
    response_model=WAYPOINT_MODELS,
    responses={**QUERY_ERRORS, **PNG_RESPONSE},
    summary="Way points of the least-cost route",
)
async def post_waypoints(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: WaypointsRequest
) -> dict | Response:
    """Ramer–Douglas–Peucker way points; no straight leg between them crosses NO-GO.
    `format: png` draws them on the route over the raster; `alternatives: k` as on route."""
    return await _answer(raster, pool, limits, body, body.epsilon_m)


@router.get(
    "/rasters/{name}/waypoints",
    response_model=WAYPOINT_MODELS,
    responses={**QUERY_ERRORS, **PNG_RESPONSE},
    summary="Way points (query string)",
)
async def get_waypoints(
    raster: RasterQueryDep,
    pool: PoolDep,
    limits: LimitsDep,
    start: StartQ,
    destination: DestQ,
    epsilon_m: Annotated[float, Query(examples=[12.5])] = 12.5,
    max_speed_mps: SpeedQ = None,
    crs: CrsQ = None,
    corner_cutting: CutQ = False,
    format: FormatQ = "json",
    alternatives: AltQ = 1,
    max_stretch: StretchQ = 1.3,
    max_shared: SharedQ = 0.5,
    corridor_cells: CorridorQ = 3,
    neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
    snap: SnapQ = False,
    snap_max_m: SnapMaxQ = None,
) -> dict | Response:
    body = WaypointsRequest.model_validate(
        {
            **ends(start, destination, crs),
            "epsilon_m": epsilon_m,
            "max_speed_mps": max_speed_mps,
            "format": format,
            **options(corner_cutting, neighbours, slope_distance),
            **snapping(snap, snap_max_m),
            **alternative_fields(alternatives, max_stretch, max_shared, corridor_cells),
        }
    )
    return await post_waypoints(raster, pool, limits, body)
