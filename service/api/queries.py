"""Resistance, route, way points and line: POST with JSON, GET with a query string."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Response

from service import queries
from service.api.deps import PoolDep, RasterDep, reject_unknown_query
from service.api.examples import QUERY_DESTINATION, QUERY_START
from service.api.pictures import PNG_RESPONSE, route_picture
from service.api.schemas import (
    ErrorBody,
    Format,
    LineRequest,
    LineResponse,
    ResistanceRequest,
    ResistanceResponse,
    RouteFeature,
    RouteRequest,
    RouteResponse,
    WaypointsRequest,
    WaypointsResponse,
)

router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])

_ERRORS = {
    404: {"model": ErrorBody, "description": "raster_not_found"},
    413: {"model": ErrorBody, "description": "request_too_large"},
    422: {"model": ErrorBody, "description": "validation_error, point_outside_raster, "
                                             "endpoint_no_go, no_route, no_elevation"},
    503: {"model": ErrorBody, "description": "overloaded (with Retry-After)"},
    504: {"model": ErrorBody, "description": "timeout"},
}

StartQ = Annotated[str, Query(description="x,y (or lon,lat / col,row with crs)",
                              examples=[QUERY_START], max_length=100)]
DestQ = Annotated[str, Query(description="x,y (or lon,lat / col,row with crs)",
                             examples=[QUERY_DESTINATION], max_length=100)]
CrsQ = Annotated[str | None, Query(description="EPSG:4326, pixel, or omit", max_length=32)]
SpeedQ = Annotated[float | None, Query(description="unit top speed (m/s)", examples=[4.0])]
CutQ = Annotated[bool, Query(description="allow diagonal squeeze between NO-GO cells")]
FormatQ = Annotated[Format, Query(description="json, geojson, or png (a picture)")]
SlopeQ = Annotated[bool, Query(description="3-D step lengths over the raster's elevation")]


def _pair(text: str) -> list[str]:
    """``"x,y"`` -> ``["x", "y"]``; pydantic then checks they are finite numbers."""
    return [part.strip() for part in text.split(",")]


def _common(start: str, destination: str, crs: str | None) -> dict:
    return {"start": _pair(start), "destination": _pair(destination), "crs": crs}


@router.post("/rasters/{name}/resistance", response_model=ResistanceResponse,
             responses=_ERRORS, summary="Terrain resistance over one time step")
async def post_resistance(raster: RasterDep, pool: PoolDep, body: ResistanceRequest) -> dict:
    """Walk the least-cost (or straight) path for one time step.

    `resistance = 1 - speed_factor`, where `speed_factor = mean_speed / max_speed`:
    the simulator multiplies the unit's speed by `1 - resistance`.
    """
    return await pool.run(queries.resistance, raster, body.start, body.destination,
                              time_step_s=body.time_step_s, max_speed_mps=body.max_speed_mps,
                              path=body.path, crs=body.crs, corner_cutting=body.corner_cutting,
                              slope_distance=body.slope_distance)


@router.get("/rasters/{name}/resistance", response_model=ResistanceResponse,
            responses=_ERRORS, summary="Resistance over one time step (query string)")
async def get_resistance(
    raster: RasterDep, pool: PoolDep, start: StartQ, destination: DestQ,
    time_step_s: Annotated[float, Query(examples=[60.0])],
    max_speed_mps: Annotated[float, Query(examples=[4.0])],
    path: Literal["least_cost", "straight"] = "least_cost",
    crs: CrsQ = None, corner_cutting: CutQ = False, slope_distance: SlopeQ = False,
) -> dict:
    body = ResistanceRequest.model_validate({
        **_common(start, destination, crs), "time_step_s": time_step_s,
        "max_speed_mps": max_speed_mps, "path": path, "corner_cutting": corner_cutting,
        "slope_distance": slope_distance,
    })
    return await post_resistance(raster, pool, body)


@router.post("/rasters/{name}/route", response_model=RouteResponse | RouteFeature,
             responses={**_ERRORS, **PNG_RESPONSE}, summary="Least-cost route")
async def post_route(raster: RasterDep, pool: PoolDep, body: RouteRequest) -> dict | Response:
    """The optimal 8-connected route; `format: geojson` gives a GeoJSON Feature (lon/lat),
    `format: png` a picture of it over the raster."""
    if body.format == "png":
        return await route_picture(raster, pool, body)
    return await pool.run(queries.route, raster, body.start, body.destination, crs=body.crs,
                         max_speed_mps=body.max_speed_mps, corner_cutting=body.corner_cutting,
                         geojson=body.format == "geojson", slope_distance=body.slope_distance)


@router.get("/rasters/{name}/route", response_model=RouteResponse | RouteFeature,
            responses={**_ERRORS, **PNG_RESPONSE}, summary="Least-cost route (query string)")
async def get_route(
    raster: RasterDep, pool: PoolDep, start: StartQ, destination: DestQ,
    max_speed_mps: SpeedQ = None, crs: CrsQ = None, corner_cutting: CutQ = False,
    format: FormatQ = "json", slope_distance: SlopeQ = False,
) -> dict | Response:
    body = RouteRequest.model_validate({
        **_common(start, destination, crs), "max_speed_mps": max_speed_mps,
        "corner_cutting": corner_cutting, "format": format, "slope_distance": slope_distance,
    })
    return await post_route(raster, pool, body)


@router.post("/rasters/{name}/waypoints", response_model=WaypointsResponse | RouteFeature,
             responses={**_ERRORS, **PNG_RESPONSE},
             summary="Way points of the least-cost route")
async def post_waypoints(raster: RasterDep, pool: PoolDep,
                         body: WaypointsRequest) -> dict | Response:
    """Ramer–Douglas–Peucker way points; no straight leg between them crosses NO-GO.
    `format: png` draws them on the route over the raster."""
    if body.format == "png":
        return await route_picture(raster, pool, body, body.epsilon_m)
    return await pool.run(queries.waypoints, raster, body.start, body.destination, crs=body.crs,
                             epsilon_m=body.epsilon_m, max_speed_mps=body.max_speed_mps,
                             corner_cutting=body.corner_cutting,
                             geojson=body.format == "geojson",
                             slope_distance=body.slope_distance)


@router.get("/rasters/{name}/waypoints", response_model=WaypointsResponse | RouteFeature,
            responses={**_ERRORS, **PNG_RESPONSE}, summary="Way points (query string)")
async def get_waypoints(
    raster: RasterDep, pool: PoolDep, start: StartQ, destination: DestQ,
    epsilon_m: Annotated[float, Query(examples=[12.5])] = 12.5,
    max_speed_mps: SpeedQ = None, crs: CrsQ = None, corner_cutting: CutQ = False,
    format: FormatQ = "json", slope_distance: SlopeQ = False,
) -> dict | Response:
    body = WaypointsRequest.model_validate({
        **_common(start, destination, crs), "epsilon_m": epsilon_m,
        "max_speed_mps": max_speed_mps, "corner_cutting": corner_cutting, "format": format,
        "slope_distance": slope_distance,
    })
    return await post_waypoints(raster, pool, body)


@router.post("/rasters/{name}/line", response_model=LineResponse, responses=_ERRORS,
             summary="Cells of the straight line")
async def post_line(raster: RasterDep, pool: PoolDep, body: LineRequest) -> dict:
    """The straight line's cells ([col, row]), their resistance, and its first NO-GO cell."""
    return await pool.run(queries.line, raster, body.start, body.destination, crs=body.crs)


@router.get("/rasters/{name}/line", response_model=LineResponse, responses=_ERRORS,
            summary="Cells of the straight line (query string)")
async def get_line(
    raster: RasterDep, pool: PoolDep, start: StartQ, destination: DestQ, crs: CrsQ = None,
) -> dict:
    body = LineRequest.model_validate(_common(start, destination, crs))
    return await post_line(raster, pool, body)
