"""``/rasters/{name}/path/check``: is the instructor's path passable, leg by leg?"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query

from service.api.deps import LimitsDep, PoolDep, RasterDep, RasterQueryDep, reject_unknown_query
from service.api.routes.params import (
    CrsQ,
    CutQ,
    NeighboursQ,
    SlopeQ,
    SnapMaxQ,
    SnapQ,
    options,
    points_of,
    snapping,
)
from service.api.routes.resistance import QUERY_ERRORS
from service.api.schemas.common import with_scenario
from service.api.schemas.pathcheck import (
    PathCheckFeatureCollection,
    PathCheckRequest,
    PathCheckResponse,
)
from service.ops.pathcheck import path_check

router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])


@router.post(
    "/rasters/{name}/path/check",
    response_model=PathCheckResponse | PathCheckFeatureCollection,
    responses=QUERY_ERRORS,
    summary="Check a path of way points before sending a unit",
)
async def post_path_check(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: PathCheckRequest
) -> dict:
    """For each leg: passable on a straight line? Where does it first hit NO-GO, how long
    does it take, and (for a blocked leg) the least-cost detour with its way points.
    `format: geojson` gives a FeatureCollection of legs and detours (lon/lat)."""
    return with_scenario(
        await pool.run(
            path_check,
            raster,
            body.waypoints,
            body.route_options(),
            limits,
            max_speed_mps=body.max_speed_mps,
            crs=body.crs,
            epsilon_m=body.epsilon_m,
            geojson=body.format == "geojson",
        )
    )


@router.get(
    "/rasters/{name}/path/check",
    response_model=PathCheckResponse | PathCheckFeatureCollection,
    responses=QUERY_ERRORS,
    summary="Check a path (query string)",
)
async def get_path_check(
    raster: RasterQueryDep,
    pool: PoolDep,
    limits: LimitsDep,
    waypoints: Annotated[
        str,
        Query(
            description="x,y;x,y;... (at least two)",
            examples=["314575,6405775;319575,6395775"],
            max_length=2000,
        ),
    ],
    max_speed_mps: Annotated[float, Query(examples=[4.0])],
    crs: CrsQ = None,
    corner_cutting: CutQ = False,
    neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
    snap: SnapQ = False,
    snap_max_m: SnapMaxQ = None,
    epsilon_m: Annotated[float, Query(examples=[12.5])] = 12.5,
    format: Literal["json", "geojson"] = "json",
) -> dict:
    body = PathCheckRequest.model_validate(
        {
            "waypoints": points_of(waypoints),
            "max_speed_mps": max_speed_mps,
            "crs": crs,
            **options(corner_cutting, neighbours, slope_distance),
            **snapping(snap, snap_max_m),
            "epsilon_m": epsilon_m,
            "format": format,
        }
    )
    return await post_path_check(raster, pool, limits, body)
