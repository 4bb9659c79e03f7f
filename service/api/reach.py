"""Cost-distance rasters (GeoTIFF) and isochrones (GeoJSON or GeoTIFF)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query, Request, Response

from service import reach
from service.api.deps import PoolDep, RasterDep, reject_unknown_query
from service.api.examples import QUERY_START
from service.api.queries import _ERRORS as QUERY_ERRORS
from service.api.reach_schemas import (
    TIFF_RESPONSE,
    CostDistanceRequest,
    IsochroneCollection,
    IsochroneRequest,
)
from service.api.schemas import ErrorBody

router = APIRouter(tags=["reach"], dependencies=[Depends(reject_unknown_query)])

_ERRORS: dict[int | str, dict] = {
    **QUERY_ERRORS,
    413: {"model": ErrorBody, "description": "cost_distance_too_large"},
    422: {"model": ErrorBody, "description": "validation_error, point_outside_raster, "
                                             "endpoint_no_go"},
}


def _max_cells(request: Request) -> int:
    return request.app.state.settings.cost_distance_max_cells


def _tiff(data: bytes, what: str) -> Response:
    return Response(data, media_type="image/tiff",
                    headers={"Content-Disposition": f'attachment; filename="{what}.tif"'})


@router.post("/rasters/{name}/cost-distance", response_class=Response,
             responses={**TIFF_RESPONSE, **_ERRORS}, summary="Cost-distance raster (GeoTIFF)")
async def post_cost_distance(raster: RasterDep, pool: PoolDep, request: Request,
                             body: CostDistanceRequest) -> Response:
    """Accumulated least cost from the nearest source to every cell (GRASS `r.cost`), or
    the back-link direction raster; cells beyond `max_cost_m` or closed off are nodata."""
    data = await pool.run(reach.cost_distance_tiff, raster, body.sources, crs=body.crs,
                          max_cost_m=body.max_cost_m, corner_cutting=body.corner_cutting,
                          output=body.output, max_cells=_max_cells(request))
    return _tiff(data, f"{raster.name}-{body.output}")


@router.get("/rasters/{name}/cost-distance", response_class=Response,
            responses={**TIFF_RESPONSE, **_ERRORS},
            summary="Cost-distance raster (query string)")
async def get_cost_distance(
    raster: RasterDep, pool: PoolDep, request: Request,
    source: Annotated[list[str], Query(description="x,y (repeat for several sources)",
                                       examples=[[QUERY_START]])],
    crs: Annotated[str | None, Query(description="EPSG:4326, pixel, or omit",
                                     max_length=32)] = None,
    max_cost_m: Annotated[float | None, Query(description="cost budget (GO metres)")] = None,
    corner_cutting: Annotated[bool, Query(description="allow diagonal squeeze")] = False,
    output: Literal["cost", "direction"] = "cost",
) -> Response:
    body = CostDistanceRequest.model_validate({
        "sources": [[part.strip() for part in s.split(",")] for s in source], "crs": crs,
        "max_cost_m": max_cost_m, "corner_cutting": corner_cutting, "output": output,
    })
    return await post_cost_distance(raster, pool, request, body)


@router.post("/rasters/{name}/isochrone", response_model=IsochroneCollection,
             responses={200: {"content": {"image/tiff": {
                 "schema": {"type": "string", "format": "binary"}}},
                 "description": "GeoJSON polygons, or with `format: geotiff` the travel-time "
                                "raster"}, **_ERRORS},
             summary="Isochrones: how far a unit gets in each time budget")
async def post_isochrone(raster: RasterDep, pool: PoolDep, request: Request,
                         body: IsochroneRequest) -> dict | Response:
    """The cells a unit at `max_speed_mps` reaches within each of `times_s` (cost <= T x
    vmax), as lon/lat polygons simplified by `generalize_m`, or as a GeoTIFF of travel time."""
    answer = await pool.run(reach.isochrone, raster, body.point, crs=body.crs,
                            max_speed_mps=body.max_speed_mps, times_s=body.times_s,
                            generalize_m=body.generalize_m,
                            corner_cutting=body.corner_cutting, format=body.format,
                            coordinates=body.coordinates, max_cells=_max_cells(request))
    if body.format == "geotiff":
        return _tiff(answer, f"{raster.name}-travel-time")
    return answer
