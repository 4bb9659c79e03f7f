"""Resistance, route, way points and line: POST with JSON, GET with a query string."""

from __future__ import annotations

from functools import partial
from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Response

from service import queries
from service.alternatives import route_alternatives
from service.api.deps import PoolDep, RasterDep, reject_unknown_query
from service.api.examples import QUERY_DESTINATION, QUERY_START
from service.api.fastjson import json_response
from service.api.pictures import PNG_RESPONSE, route_picture
from service.api.schemas import (
    Format,
    LineRequest,
    LineResponse,
    ResistanceRequest,
    ResistanceResponse,
    RouteAlternativesResponse,
    RouteFeature,
    RouteFeatureCollection,
    RouteRequest,
    RouteResponse,
    WaypointsAlternativesResponse,
    WaypointsRequest,
    WaypointsResponse,
    error_responses,
)
from service.errors import InvalidInput
from service.legs import resistance_along

router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])

_ERRORS = error_responses(
    s413="request_too_large",
    s422="validation_error, point_outside_raster, endpoint_no_go, no_route, no_elevation, "
         "search_too_large")

StartQ = Annotated[str, Query(description="x,y (or lon,lat / col,row with crs)",
                              examples=[QUERY_START], max_length=100)]
DestQ = Annotated[str, Query(description="x,y (or lon,lat / col,row with crs)",
                             examples=[QUERY_DESTINATION], max_length=100)]
CrsQ = Annotated[str | None, Query(description="EPSG:4326, pixel, or omit", max_length=32)]
SpeedQ = Annotated[float | None, Query(description="unit top speed (m/s)", examples=[4.0])]
CutQ = Annotated[bool, Query(description="allow diagonal squeeze between NO-GO cells")]
FormatQ = Annotated[Format, Query(description="json, geojson, or png (a picture)")]
NeighboursQ = Annotated[int, Query(description="8, or 16 with knight's moves")]
SlopeQ = Annotated[bool, Query(description="3-D step lengths over the raster's elevation")]


def _pair(text: str) -> list[str]:
    """``"x,y"`` -> ``["x", "y"]``; pydantic then checks they are finite numbers."""
    return [part.strip() for part in text.split(",")]


def _common(start: str, destination: str, crs: str | None) -> dict:
    return {"start": _pair(start), "destination": _pair(destination), "crs": crs}


def _points(text: str | None) -> list[list[str]]:
    """``"x,y;x,y"`` -> ``[["x", "y"], ["x", "y"]]`` (empty for none)."""
    return [_pair(p) for p in text.split(";") if p.strip()] if text else []


# -- alternatives (issue 7, item 1) -------------------------------------------------
AltQ = Annotated[int, Query(description="routes wanted, 1..5", examples=[3])]
StretchQ = Annotated[float, Query(description="largest cost / optimum", examples=[1.3])]
SharedQ = Annotated[float, Query(description="largest shared share of length, 0..1")]
CorridorQ = Annotated[int, Query(description="cells either side counted as shared")]
ROUTE_MODELS = RouteAlternativesResponse | RouteResponse | RouteFeature | RouteFeatureCollection
WAYPOINT_MODELS = (WaypointsAlternativesResponse | WaypointsResponse | RouteFeature
                   | RouteFeatureCollection)


def _alternatives_query(alternatives, max_stretch, max_shared, corridor_cells) -> dict:
    return {"alternatives": alternatives, "max_stretch": max_stretch,
            "max_shared": max_shared, "corridor_cells": corridor_cells}


async def _alternatives(raster, pool, body, epsilon_m=None) -> dict:
    if body.format == "png":
        raise InvalidInput("alternatives > 1 cannot be drawn as png; ask for json or geojson")
    return await pool.run(
        route_alternatives, raster, body.start, body.destination,
        alternatives=body.alternatives, max_stretch=body.max_stretch,
        max_shared=body.max_shared, corridor_cells=body.corridor_cells, crs=body.crs,
        max_speed_mps=body.max_speed_mps, corner_cutting=body.corner_cutting,
        geojson=body.format == "geojson", epsilon_m=epsilon_m)


@router.post("/rasters/{name}/resistance", response_model=ResistanceResponse,
             responses=_ERRORS, summary="Terrain resistance over one time step")
async def post_resistance(raster: RasterDep, pool: PoolDep, body: ResistanceRequest) -> Response:
    """Walk the least-cost (or straight) path for one time step.

    `resistance = 1 - speed_factor`, where `speed_factor = mean_speed / max_speed`:
    the simulator multiplies the unit's speed by `1 - resistance`. With `then` (the way
    points after `destination`) the step goes on along the next legs once a way point is
    reached; `waypoints_passed` counts the way points reached.
    """
    if body.then:  # several legs: always a job for the worker pool
        return await pool.run(resistance_along, raster, body.start, body.destination,
                              time_step_s=body.time_step_s, max_speed_mps=body.max_speed_mps,
                              then=body.then, path=body.path, crs=body.crs,
                              corner_cutting=body.corner_cutting, neighbours=body.neighbours,
                              slope_distance=body.slope_distance)
    # A time step toward a destination already searched is answered from the reuse
    # cache in microseconds, right here; a step that needs a search goes to the bounded
    # worker pool so the event loop keeps serving others (503/504 apply there). The dict
    # is built from plain floats and ints: it leaves as JSON without a second validation.
    args = (raster, body.start, body.destination)
    kwargs = {"time_step_s": body.time_step_s, "max_speed_mps": body.max_speed_mps,
              "path": body.path, "crs": body.crs, "corner_cutting": body.corner_cutting,
              "neighbours": body.neighbours, "slope_distance": body.slope_distance}
    try:
        result = queries.resistance(*args, **kwargs, search=False)
    except queries.SearchNeeded:
        result = await pool.run(partial(queries.resistance, *args, **kwargs))
    return json_response(result)


@router.get("/rasters/{name}/resistance", response_model=ResistanceResponse,
            responses=_ERRORS, summary="Resistance over one time step (query string)")
async def get_resistance(
    raster: RasterDep, pool: PoolDep, start: StartQ, destination: DestQ,
    time_step_s: Annotated[float, Query(examples=[60.0])],
    max_speed_mps: Annotated[float, Query(examples=[4.0])],
    path: Literal["least_cost", "straight"] = "least_cost",
    crs: CrsQ = None, corner_cutting: CutQ = False, neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
    then: Annotated[str | None, Query(description="way points after destination: "
                                      "x,y;x,y;...", max_length=2000)] = None,
) -> dict:
    body = ResistanceRequest.model_validate({
        **_common(start, destination, crs), "time_step_s": time_step_s,
        "max_speed_mps": max_speed_mps, "path": path, "corner_cutting": corner_cutting,
        "then": _points(then), "neighbours": neighbours, "slope_distance": slope_distance,
    })
    return await post_resistance(raster, pool, body)


@router.post("/rasters/{name}/route", response_model=ROUTE_MODELS,
             responses={**_ERRORS, **PNG_RESPONSE}, summary="Least-cost route")
async def post_route(raster: RasterDep, pool: PoolDep, body: RouteRequest) -> dict | Response:
    """The optimal 8-connected route; `format: geojson` gives a GeoJSON Feature (lon/lat),
    `format: png` a picture of it over the raster. `alternatives: k` adds up to k routes
    (the optimum first) within `max_stretch` of the optimum that share at most
    `max_shared` of their length; geojson is then a FeatureCollection."""
    if body.alternatives > 1:
        return await _alternatives(raster, pool, body)
    if body.format == "png":
        return await route_picture(raster, pool, body)
    return await pool.run(queries.route, raster, body.start, body.destination, crs=body.crs,
                         max_speed_mps=body.max_speed_mps, corner_cutting=body.corner_cutting,
                         geojson=body.format == "geojson", neighbours=body.neighbours,
                         slope_distance=body.slope_distance)


@router.get("/rasters/{name}/route", response_model=ROUTE_MODELS,
            responses={**_ERRORS, **PNG_RESPONSE}, summary="Least-cost route (query string)")
async def get_route(
    raster: RasterDep, pool: PoolDep, start: StartQ, destination: DestQ,
    max_speed_mps: SpeedQ = None, crs: CrsQ = None, corner_cutting: CutQ = False,
    format: FormatQ = "json", alternatives: AltQ = 1, max_stretch: StretchQ = 1.3,
    max_shared: SharedQ = 0.5, corridor_cells: CorridorQ = 3, neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
) -> dict | Response:
    body = RouteRequest.model_validate({
        **_common(start, destination, crs), "max_speed_mps": max_speed_mps,
        "corner_cutting": corner_cutting, "format": format, "neighbours": neighbours,
        "slope_distance": slope_distance,
        **_alternatives_query(alternatives, max_stretch, max_shared, corridor_cells),
    })
    return await post_route(raster, pool, body)


@router.post("/rasters/{name}/waypoints", response_model=WAYPOINT_MODELS,
             responses={**_ERRORS, **PNG_RESPONSE},
             summary="Way points of the least-cost route")
async def post_waypoints(raster: RasterDep, pool: PoolDep,
                         body: WaypointsRequest) -> dict | Response:
    """Ramer–Douglas–Peucker way points; no straight leg between them crosses NO-GO.
    `format: png` draws them on the route over the raster; `alternatives: k` as on route."""
    if body.alternatives > 1:
        return await _alternatives(raster, pool, body, body.epsilon_m)
    if body.format == "png":
        return await route_picture(raster, pool, body, body.epsilon_m)
    return await pool.run(queries.waypoints, raster, body.start, body.destination, crs=body.crs,
                             epsilon_m=body.epsilon_m, max_speed_mps=body.max_speed_mps,
                             corner_cutting=body.corner_cutting,
                             geojson=body.format == "geojson", neighbours=body.neighbours,
                             slope_distance=body.slope_distance)


@router.get("/rasters/{name}/waypoints", response_model=WAYPOINT_MODELS,
            responses={**_ERRORS, **PNG_RESPONSE}, summary="Way points (query string)")
async def get_waypoints(
    raster: RasterDep, pool: PoolDep, start: StartQ, destination: DestQ,
    epsilon_m: Annotated[float, Query(examples=[12.5])] = 12.5,
    max_speed_mps: SpeedQ = None, crs: CrsQ = None, corner_cutting: CutQ = False,
    format: FormatQ = "json", alternatives: AltQ = 1, max_stretch: StretchQ = 1.3,
    max_shared: SharedQ = 0.5, corridor_cells: CorridorQ = 3, neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
) -> dict | Response:
    body = WaypointsRequest.model_validate({
        **_common(start, destination, crs), "epsilon_m": epsilon_m,
        "max_speed_mps": max_speed_mps, "corner_cutting": corner_cutting, "format": format,
        **_alternatives_query(alternatives, max_stretch, max_shared, corridor_cells),
        "neighbours": neighbours, "slope_distance": slope_distance,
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
