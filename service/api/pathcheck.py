"""``/rasters/{name}/path/check``: is the instructor's path passable, leg by leg?"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Query
from pydantic import BaseModel, ConfigDict, Field, field_validator

from service.api.deps import PoolDep, RasterDep, reject_unknown_query
from service.api.examples import EXAMPLE
from service.api.queries import _ERRORS, CrsQ, CutQ, _points
from service.api.schemas import (
    MAX_THEN,
    Cell,
    Coordinate,
    CornerCutting,
    CrsField,
    Finite,
    RouteFeature,
    Speed,
    _Request,
)
from service.pathcheck import path_check


class PathCheckRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        EXAMPLE["path_check"]]})

    waypoints: list[Coordinate] = Field(min_length=2, max_length=MAX_THEN,
                                        description="the instructor's way points, in order")
    max_speed_mps: Speed
    crs: CrsField = None
    corner_cutting: CornerCutting = False
    epsilon_m: Finite = Field(12.5, ge=0, description="way-point tolerance of detours (m)")
    format: Literal["json", "geojson"] = "json"

    @field_validator("crs")
    @classmethod
    def _crs_known(cls, value: str | None) -> str | None:
        return _Request._crs_known(value)


class NoGoHit(BaseModel):
    point: tuple[float, float] = Field(description="where the unit is stopped: the edge "
                                                   "shared with the cell it cannot enter")
    cell: Cell
    reason: Literal["no_go_cell", "diagonal_squeeze"]
    distance_m: float = Field(description="distance along the straight cells to the point")


class Detour(BaseModel):
    cost_m: float
    travel_time_s: float
    length_m: float
    mean_resistance: float
    cell_count: int
    waypoints: list[tuple[float, float]]


class LegError(BaseModel):
    code: str
    detail: str


class LegCheck(BaseModel):
    leg: int = Field(description="index: from waypoints[leg] to waypoints[leg + 1]")
    start_cell: Cell
    destination_cell: Cell
    passable: bool = Field(description="the straight line meets no NO-GO cell or squeeze")
    straight_length_m: float
    straight_time_s: float | None = Field(description="walk time of the straight cells at "
                                                      "max_speed_mps, if passable")
    first_no_go: NoGoHit | None
    detour: Detour | None = Field(description="least-cost route between the leg's ends, "
                                              "for a blocked leg")
    detour_error: LegError | None = Field(description="why a blocked leg has no detour")


class _PathCheckSummary(BaseModel):
    raster: str
    crs: str
    corner_cutting: bool
    max_speed_mps: float
    epsilon_m: float
    leg_count: int
    all_passable: bool
    blocked_legs: list[int]
    straight_time_s: float = Field(description="summed straight time of passable legs")
    total_time_s: float | None = Field(description="passable legs straight plus blocked "
                                                   "legs' detours (null if one has none)")


class PathCheckResponse(_PathCheckSummary):
    legs: list[LegCheck]


class PathCheckFeatureCollection(BaseModel):
    type: Literal["FeatureCollection"]
    properties: _PathCheckSummary
    features: list[RouteFeature] = Field(description="each leg (role leg, its straight "
                                                     "segment) then its detour (role detour)")


router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])


@router.post("/rasters/{name}/path/check",
             response_model=PathCheckResponse | PathCheckFeatureCollection,
             responses=_ERRORS, summary="Check a path of way points before sending a unit")
async def post_path_check(raster: RasterDep, pool: PoolDep, body: PathCheckRequest) -> dict:
    """For each leg: passable on a straight line? Where does it first hit NO-GO, how long
    does it take, and (for a blocked leg) the least-cost detour with its way points.
    `format: geojson` gives a FeatureCollection of legs and detours (lon/lat)."""
    return await pool.run(path_check, raster, body.waypoints, max_speed_mps=body.max_speed_mps,
                          crs=body.crs, corner_cutting=body.corner_cutting,
                          epsilon_m=body.epsilon_m, geojson=body.format == "geojson")


@router.get("/rasters/{name}/path/check",
            response_model=PathCheckResponse | PathCheckFeatureCollection,
            responses=_ERRORS, summary="Check a path (query string)")
async def get_path_check(
    raster: RasterDep, pool: PoolDep,
    waypoints: Annotated[str, Query(description="x,y;x,y;... (at least two)",
                                    examples=["314575,6405775;319575,6395775"],
                                    max_length=2000)],
    max_speed_mps: Annotated[float, Query(examples=[4.0])],
    crs: CrsQ = None, corner_cutting: CutQ = False,
    epsilon_m: Annotated[float, Query(examples=[12.5])] = 12.5,
    format: Literal["json", "geojson"] = "json",
) -> dict:
    body = PathCheckRequest.model_validate({
        "waypoints": _points(waypoints), "max_speed_mps": max_speed_mps, "crs": crs,
        "corner_cutting": corner_cutting, "epsilon_m": epsilon_m, "format": format})
    return await post_path_check(raster, pool, body)
