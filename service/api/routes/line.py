"""``/rasters/{name}/line``: the cells of the straight line between two points."""

from __future__ import annotations

from fastapi import APIRouter, Depends

from service.api.deps import LimitsDep, PoolDep, RasterDep, RasterQueryDep, reject_unknown_query
from service.api.routes.params import CrsQ, DestQ, StartQ, ends
from service.api.routes.resistance import QUERY_ERRORS
from service.api.schemas.line import LineRequest, LineResponse
from service.ops.line import line

router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])


@router.post(
    "/rasters/{name}/line",
    response_model=LineResponse,
    responses=QUERY_ERRORS,
    summary="Cells of the straight line",
)
async def post_line(raster: RasterDep, pool: PoolDep, limits: LimitsDep, body: LineRequest) -> dict:
    """The straight line's cells ([col, row]), their resistance, and its first NO-GO cell."""
    return await pool.run(line, raster, body.start, body.destination, limits, crs=body.crs)


@router.get(
    "/rasters/{name}/line",
    response_model=LineResponse,
    responses=QUERY_ERRORS,
    summary="Cells of the straight line (query string)",
)
async def get_line(
    raster: RasterQueryDep,
    pool: PoolDep,
    limits: LimitsDep,
    start: StartQ,
    destination: DestQ,
    crs: CrsQ = None,
) -> dict:
    body = LineRequest.model_validate(ends(start, destination, crs))
    return await post_line(raster, pool, limits, body)
