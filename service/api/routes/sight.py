"""Viewsheds of observers and routes out of their sight."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Response

from service.api.deps import LimitsDep, PoolDep, RasterDep, RasterQueryDep, reject_unknown_query
from service.api.errors import error_responses
from service.api.routes.resistance import QUERY_ERRORS
from service.api.schemas.common import RouteFeature, with_scenario
from service.api.schemas.route import RouteFeatureCollection
from service.api.schemas.sight import (
    ConcealedAlternativesResponse,
    ConcealedRequest,
    ConcealedResponse,
    ViewshedRequest,
    ViewshedResponse,
)
from service.errors import InvalidInput, NoElevation, PointOutsideRaster, RequestTooLarge
from service.ops import sight
from service.ops.route import concealed_route

router = APIRouter(tags=["sight"], dependencies=[Depends(reject_unknown_query)])

_ERRORS = error_responses(InvalidInput, PointOutsideRaster, NoElevation, RequestTooLarge)
_TIFF: dict[int | str, dict] = {
    200: {
        "content": {"image/tiff": {}},
        "description": "uint8 GeoTIFF of the observers' window, 1 = visible",
    }
}


def _tiff(data: bytes) -> Response:
    return Response(
        data,
        media_type="image/tiff",
        headers={"Content-Disposition": 'attachment; filename="viewshed.tif"'},
    )


@router.post(
    "/rasters/{name}/viewshed",
    response_model=ViewshedResponse,
    responses={**_ERRORS, **_TIFF},
    summary="What observers can see",
)
async def post_viewshed(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: ViewshedRequest
) -> dict | Response:
    """The union of the observers' viewsheds over the raster's elevation: a summary, or
    (`format: geotiff`) the visibility mask, at most 16 million cells."""
    observers = body.observer_list()
    if body.format == "geotiff":
        return _tiff(await pool.run(sight.viewshed_geotiff, raster, observers, body.crs, limits))
    return await pool.run(sight.viewshed, raster, observers, body.crs, limits)


@router.get(
    "/rasters/{name}/viewshed.tif",
    response_class=Response,
    responses={**_ERRORS, **_TIFF},
    summary="Visibility mask as GeoTIFF",
)
async def get_viewshed_tif(
    raster: RasterQueryDep,
    pool: PoolDep,
    limits: LimitsDep,
    observer: Annotated[
        list[str],
        Query(
            description="x,y of an observer (repeat for several)",
            examples=[["316575,6400775"]],
            min_length=1,
            max_length=16,
        ),
    ],
    eye_height_m: Annotated[float, Query(ge=0, le=10_000)] = 2.0,
    target_height_m: Annotated[float, Query(ge=0, le=10_000)] = 2.0,
    range_m: Annotated[float, Query(gt=0, le=100_000)] = 3000.0,
    crs: Annotated[
        str | None, Query(description="EPSG:4326, pixel, or omit", max_length=32)
    ] = None,
) -> Response:
    body = ViewshedRequest.model_validate(
        {
            "observers": [
                {
                    "point": [p.strip() for p in text.split(",")],
                    "eye_height_m": eye_height_m,
                    "target_height_m": target_height_m,
                    "range_m": range_m,
                }
                for text in observer
            ],
            "crs": crs,
            "format": "geotiff",
        }
    )
    answer = await post_viewshed(raster, pool, limits, body)
    assert isinstance(answer, Response)  # format geotiff
    return answer


@router.post(
    "/rasters/{name}/route/concealed",
    response_model=(
        ConcealedAlternativesResponse | ConcealedResponse | RouteFeature | RouteFeatureCollection
    ),
    responses=QUERY_ERRORS,
    summary="Route that stays out of the observers' sight",
)
async def post_concealed(
    raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: ConcealedRequest
) -> dict:
    """Minimises `time + exposure_weight × exposed time` (exposed: in a cell some observer
    sees); cost, time and exposure are reported on the real raster. Takes every route
    option (neighbours, corner cutting, slope distance, alternatives)."""
    return with_scenario(
        await pool.run(
            concealed_route,
            raster,
            body.start,
            body.destination,
            body.route_options(),
            limits,
            crs=body.crs,
            max_speed_mps=body.max_speed_mps,
            epsilon_m=body.epsilon_m,
            geojson=body.format == "geojson",
        )
    )
