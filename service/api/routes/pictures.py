"""``GET /rasters/{name}/preview.png``, and the PNG responses of route / way points."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request, Response

from service.api.deps import LimitsDep, PoolDep, RasterDep, RasterQueryDep, reject_unknown_query
from service.api.errors import error_responses
from service.api.schemas.route import RouteRequest
from service.errors import InvalidInput, PointOutsideRaster, UnsupportedCombination
from service.raster.files import AnyRaster
from service.raster.memory import CostRaster
from service.render import preview
from service.render.frame import MAX_SIDE_PX
from service.render.picture import Picture
from service.render.route import route_png

router = APIRouter(tags=["pictures"], dependencies=[Depends(reject_unknown_query)])

#: Browsers may keep a preview for ten minutes, then revalidate: the ETag is a digest of
#: the raster's content, so a reloaded or replaced raster gets new pictures.
CACHE_CONTROL = "public, max-age=600"

PNG_RESPONSE: dict[int | str, dict] = {
    200: {
        "content": {"image/png": {}},
        "description": "a PNG; `X-Bbox` (minx,miny,maxx,maxy) and `X-Crs` georeference it",
    }
}
_PREVIEW_ERRORS = error_responses(InvalidInput, PointOutsideRaster, UnsupportedCombination)


def in_memory(raster: AnyRaster) -> CostRaster:
    """The raster, if it is held in memory: pictures of one read window by window are
    not drawn (``unsupported_combination``)."""
    if not isinstance(raster, CostRaster):
        raise UnsupportedCombination(
            f"raster {raster.name!r} is read window by window; pictures are drawn only of "
            "rasters held in memory"
        )
    return raster


def png_response(picture: Picture, headers: dict | None = None) -> Response:
    """The PNG with headers that place it on the map."""
    bbox = ",".join(f"{v:.10g}" for v in picture.frame.bbox)
    return Response(
        picture.png,
        media_type="image/png",
        headers={"X-Bbox": bbox, "X-Crs": picture.crs, **(headers or {})},
    )


async def route_picture(
    raster: RasterDep,
    pool: PoolDep,
    limits: LimitsDep,
    body: RouteRequest,
    epsilon_m: float | None = None,
) -> Response:
    """``format: png`` of route (and, with ``epsilon_m``, way points), drawn on a worker."""
    picture = await pool.run(
        route_png,
        in_memory(raster),
        body.start,
        body.destination,
        body.route_options(),
        limits,
        crs=body.crs,
        max_speed_mps=body.max_speed_mps,
        epsilon_m=epsilon_m,
    )
    return png_response(picture)


@router.get(
    "/rasters/{name}/preview.png",
    response_class=Response,
    summary="Picture of a raster",
    responses={
        **PNG_RESPONSE,
        304: {"description": "not modified (If-None-Match)"},
        **_PREVIEW_ERRORS,
    },
)
async def get_preview(
    raster: RasterQueryDep,
    pool: PoolDep,
    request: Request,
    width: Annotated[
        int | None,
        Query(
            ge=1,
            le=MAX_SIDE_PX,
            description=(
                f"picture width in pixels (1..{MAX_SIDE_PX}); the height follows the bbox and "
                f"must stay <= {MAX_SIDE_PX}; default: the longer side is "
                f"{preview.DEFAULT_LONG_SIDE_PX}"
            ),
        ),
    ] = None,
    bbox: Annotated[
        str | None,
        Query(
            max_length=200,
            examples=["310000,6395000,325000,6410000"],
            description="minx,miny,maxx,maxy in the raster's CRS; must intersect the raster "
            "(parts outside it are transparent); default: the whole raster",
        ),
    ] = None,
    legend: Annotated[bool, Query(description="draw the colour legend")] = True,
) -> Response:
    """The cost raster with its colour ramp: GO pale, Maybe-GO green to brown, NO-GO slate.

    Each pixel shows the dearest cell it covers, so NO-GO stays visible when scaled down.
    Cacheable: `ETag` + `Cache-Control`; `If-None-Match` gives `304`.
    """
    raster = in_memory(raster)
    frame = preview.plan(raster, width, bbox)
    tag = await pool.run(preview.etag, raster, frame, legend)  # hashes the raster once
    headers = {"ETag": tag, "Cache-Control": CACHE_CONTROL}
    if preview.etag_matches(request.headers.get("if-none-match"), tag):
        return Response(status_code=304, headers=headers)
    picture = await pool.run(preview.render, raster, frame, legend)
    return png_response(picture, headers)
