"""Viewsheds of observers and routes out of their sight."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Response

from service import concealed
from service.api.deps import PoolDep, RasterDep, reject_unknown_query
from service.api.schemas import (
    ConcealedRequest,
    ConcealedResponse,
    ObserverSpec,
    RouteFeature,
    ViewshedRequest,
    ViewshedResponse,
    error_responses,
)

router = APIRouter(tags=["sight"], dependencies=[Depends(reject_unknown_query)])

_ERRORS = error_responses(
    s413="request_too_large (viewshed work or GeoTIFF size over its limit)",
    s422="validation_error, point_outside_raster, no_elevation, endpoint_no_go, no_route")
_TIFF = {200: {"content": {"image/tiff": {}},
               "description": "uint8 GeoTIFF of the observers' window, 1 = visible"}}


def _observers(specs: list[ObserverSpec]) -> list[concealed.Observer]:
    return [concealed.Observer(tuple(o.point), o.eye_height_m, o.target_height_m, o.range_m)
            for o in specs]


def _tiff(data: bytes) -> Response:
    return Response(data, media_type="image/tiff",
                    headers={"Content-Disposition": 'attachment; filename="viewshed.tif"'})


@router.post("/rasters/{name}/viewshed", response_model=ViewshedResponse,
             responses={**_ERRORS, **_TIFF}, summary="What observers can see")
async def post_viewshed(raster: RasterDep, pool: PoolDep,
                        body: ViewshedRequest) -> dict | Response:
    """The union of the observers' viewsheds over the raster's elevation: a summary, or
    (`format: geotiff`) the visibility mask, at most
    `concealed.MAX_VIEWSHED_TIFF_CELLS` cells."""
    observers = _observers(body.observers)
    if body.format == "geotiff":
        return _tiff(await pool.run(concealed.viewshed_geotiff, raster, observers, body.crs))
    return await pool.run(concealed.viewshed, raster, observers, body.crs)


@router.get("/rasters/{name}/viewshed.tif", response_class=Response,
            responses={**_ERRORS, **_TIFF}, summary="Visibility mask as GeoTIFF")
async def get_viewshed_tif(
    raster: RasterDep, pool: PoolDep,
    observer: Annotated[list[str], Query(
        description="x,y of an observer (repeat for several)", examples=[["316575,6400775"]],
        min_length=1, max_length=16)],
    eye_height_m: Annotated[float, Query(ge=0, le=10_000)] = 2.0,
    target_height_m: Annotated[float, Query(ge=0, le=10_000)] = 2.0,
    range_m: Annotated[float, Query(gt=0, le=100_000)] = 3000.0,
    crs: Annotated[str | None, Query(description="EPSG:4326, pixel, or omit",
                                     max_length=32)] = None,
) -> Response:
    body = ViewshedRequest.model_validate({
        "observers": [{"point": [p.strip() for p in text.split(",")],
                       "eye_height_m": eye_height_m, "target_height_m": target_height_m,
                       "range_m": range_m} for text in observer],
        "crs": crs, "format": "geotiff"})
    return await post_viewshed(raster, pool, body)


@router.post("/rasters/{name}/route/concealed", response_model=ConcealedResponse | RouteFeature,
             responses=_ERRORS, summary="Route that stays out of the observers' sight")
async def post_concealed(raster: RasterDep, pool: PoolDep, body: ConcealedRequest) -> dict:
    """Minimises `time + exposure_weight × exposed time` (exposed: in a cell some observer
    sees); cost, time and exposure are reported on the real raster."""
    return await pool.run(
        concealed.concealed_route, raster, body.start, body.destination,
        _observers(body.observers), crs=body.crs, exposure_weight=body.exposure_weight,
        max_speed_mps=body.max_speed_mps, corner_cutting=body.corner_cutting,
        slope_distance=body.slope_distance, epsilon_m=body.epsilon_m,
        geojson=body.format == "geojson")
