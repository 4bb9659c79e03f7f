"""``GET /rasters/{name}/relief.png``: shaded relief of a raster's elevation layer."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Response

from service.api.deps import PoolDep, RasterQueryDep, reject_unknown_query
from service.api.errors import error_responses
from service.api.routes.pictures import CACHE_CONTROL, PNG_RESPONSE, in_memory, png_response
from service.errors import InvalidInput, NoElevation, PointOutsideRaster
from service.render import preview, relief
from service.render.frame import MAX_SIDE_PX

router = APIRouter(tags=["pictures"], dependencies=[Depends(reject_unknown_query)])


@router.get(
    "/rasters/{name}/relief.png",
    response_class=Response,
    summary="Shaded relief of a raster",
    responses={**PNG_RESPONSE, **error_responses(InvalidInput, PointOutsideRaster, NoElevation)},
)
async def get_relief(
    raster: RasterQueryDep,
    pool: PoolDep,
    width: Annotated[
        int | None,
        Query(
            ge=1,
            le=MAX_SIDE_PX,
            description=(f"picture width in pixels (1..{MAX_SIDE_PX}), as for preview.png"),
        ),
    ] = None,
    bbox: Annotated[
        str | None,
        Query(
            max_length=200,
            examples=["310000,6395000,325000,6410000"],
            description="minx,miny,maxx,maxy in the raster's CRS, as for preview.png; "
            "default: the whole raster",
        ),
    ] = None,
) -> Response:
    """Horn's hillshade of the elevation layer (sun at 315°, 45° high), grey with alpha.

    Georeferenced as `preview.png` (`X-Bbox`, `X-Crs`), so one lies on the other; only for
    rasters with `has_elevation` (else `422 no_elevation`).
    """
    raster = in_memory(raster)
    frame = preview.plan(raster, width, bbox)
    picture = await pool.run(relief.render, raster, frame)
    return png_response(picture, {"Cache-Control": CACHE_CONTROL})
