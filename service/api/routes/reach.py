"""Cost-distance rasters (GeoTIFF) and isochrones (GeoJSON or GeoTIFF)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Response

from service.api.deps import LimitsDep, PoolDep, RasterDep, RasterQueryDep, reject_unknown_query
from service.api.errors import error_responses
from service.api.examples import QUERY_START
from service.api.routes.params import NeighboursQ, SlopeQ, options
from service.api.schemas.reach import (
    TIFF_RESPONSE,
    CostDistanceRequest,
    IsochroneCollection,
    IsochroneRequest,
)
from service.errors import (
    CostDistanceTooLarge,
    EndpointNoGo,
    InvalidInput,
    PointOutsideRaster,
    UnsupportedCombination,
)
from service.ops import reach

router = APIRouter(tags=["reach"], dependencies=[Depends(reject_unknown_query)])

_ERRORS = error_responses(
    InvalidInput, PointOutsideRaster, EndpointNoGo, UnsupportedCombination, CostDistanceTooLarge
)


def _tiff(data: bytes, what: str) -> Response:
    return Response(
        data,
        media_type="image/tiff",
        headers={"Content-Disposition": f'attachment; filename="{what}.tif"'},
    )


@router.post(
    "/rasters/{name}/cost-distance",
    response_class=Response,
    responses={**TIFF_RESPONSE, **_ERRORS},
    summary="Cost-distance raster (GeoTIFF)",
)
async def post_cost_distance(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: CostDistanceRequest
) -> Response:
    """Accumulated least cost from the nearest source to every cell (GRASS `r.cost`), or
    the back-link direction raster; cells beyond `max_cost_m` or closed off are nodata."""
    data = await pool.run(
        reach.cost_distance_tiff,
        raster,
        body.sources,
        body.route_options(),
        limits,
        crs=body.crs,
        max_cost_m=body.max_cost_m,
        output=body.output,
    )
    return _tiff(data, f"{raster.name}-{body.output}")


@router.get(
    "/rasters/{name}/cost-distance",
    response_class=Response,
    responses={**TIFF_RESPONSE, **_ERRORS},
    summary="Cost-distance raster (query string)",
)
async def get_cost_distance(
    raster: RasterQueryDep,
    pool: PoolDep,
    limits: LimitsDep,
    source: Annotated[
        list[str], Query(description="x,y (repeat for several sources)", examples=[[QUERY_START]])
    ],
    crs: Annotated[
        str | None, Query(description="EPSG:4326, pixel, or omit", max_length=32)
    ] = None,
    max_cost_m: Annotated[float | None, Query(description="cost budget (GO metres)")] = None,
    corner_cutting: Annotated[bool, Query(description="allow diagonal squeeze")] = False,
    output: Literal["cost", "direction"] = "cost",
    neighbours: NeighboursQ = 8,
    slope_distance: SlopeQ = False,
) -> Response:
    body = CostDistanceRequest.model_validate(
        {
            "sources": [[part.strip() for part in s.split(",")] for s in source],
            "crs": crs,
            "max_cost_m": max_cost_m,
            "output": output,
            **options(corner_cutting, neighbours, slope_distance),
        }
    )
    return await post_cost_distance(raster, pool, limits, body)


@router.post(
    "/rasters/{name}/isochrone",
    response_model=IsochroneCollection,
    responses={
        200: {
            "content": {"image/tiff": {"schema": {"type": "string", "format": "binary"}}},
            "description": "GeoJSON polygons, or with `format: geotiff` the travel-time raster",
        },
        **_ERRORS,
    },
    summary="Isochrones: how far a unit gets in each time budget",
)
async def post_isochrone(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: IsochroneRequest
) -> dict | Response:
    """The cells a unit at `max_speed_mps` reaches within each of `times_s` (cost <= T x
    vmax), as lon/lat polygons simplified by `generalize_m`, or as a GeoTIFF of travel time."""
    answer = await pool.run(
        reach.isochrone,
        raster,
        body.point,
        body.route_options(),
        limits,
        crs=body.crs,
        max_speed_mps=body.max_speed_mps,
        times_s=body.times_s,
        generalize_m=body.generalize_m,
        format=body.format,
        coordinates=body.coordinates,
    )
    if body.format == "geotiff":
        return _tiff(answer, f"{raster.name}-travel-time")
    return answer
