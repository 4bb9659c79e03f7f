"""Checking an instructor's path of way points, leg by leg."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from service.api.examples import EXAMPLE
from service.api.schemas.common import (
    MAX_THEN,
    Cell,
    Coordinate,
    CrsField,
    Finite,
    RouteFeature,
    ScenarioEcho,
    ScenarioId,
    SnapEcho,
    Speed,
)
from service.api.schemas.objective import ObjectiveEcho, ObjectiveFields, ObjectiveTerms


class PathCheckRequest(ObjectiveFields):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [EXAMPLE["path_check"]]}
    )

    waypoints: list[Coordinate] = Field(
        min_length=2, max_length=MAX_THEN, description="the instructor's way points, in order"
    )
    max_speed_mps: Speed
    crs: CrsField = None
    scenario: ScenarioId = None
    epsilon_m: Finite = Field(12.5, ge=0, description="way-point tolerance of detours (m)")
    format: Literal["json", "geojson"] = "json"


class NoGoHit(BaseModel):
    point: tuple[float, float] = Field(
        description="where the unit is stopped: 1 mm short of the cell it cannot enter"
    )
    cell: Cell
    reason: Literal["no_go_cell", "diagonal_squeeze"]
    distance_m: float = Field(description="distance along the straight leg to the point")


class Detour(SnapEcho):
    cost_m: float
    travel_time_s: float
    length_m: float
    mean_resistance: float
    cell_count: int
    waypoints: list[tuple[float, float]]
    objective: ObjectiveTerms | None = Field(
        None, description="with an objective: the detour's total and terms"
    )


class LegError(BaseModel):
    code: str
    detail: str


class LegCheck(BaseModel):
    leg: int = Field(description="index: from waypoints[leg] to waypoints[leg + 1]")
    start_cell: Cell
    destination_cell: Cell
    passable: bool = Field(description="the straight line meets no NO-GO cell or squeeze")
    straight_length_m: float
    straight_time_s: float | None = Field(
        description="walk time of the straight leg at max_speed_mps, if passable"
    )
    first_no_go: NoGoHit | None
    detour: Detour | None = Field(
        description="least-cost route between the leg's ends, for a blocked leg"
    )
    detour_error: LegError | None = Field(description="why a blocked leg has no detour")


class PathCheckSummary(BaseModel):
    raster: str
    scenario: ScenarioEcho
    crs: str
    corner_cutting: bool
    neighbours: int
    slope_distance: bool
    objective: ObjectiveEcho | None = Field(
        None, description="the objective's weights detours were sought with (null: time)"
    )
    max_speed_mps: float
    epsilon_m: float
    leg_count: int
    all_passable: bool
    blocked_legs: list[int]
    straight_time_s: float = Field(description="summed straight time of passable legs")
    total_time_s: float | None = Field(
        description="passable legs straight plus blocked legs' detours (null if one has none)"
    )


class PathCheckResponse(PathCheckSummary):
    legs: list[LegCheck]


class PathCheckFeatureCollection(BaseModel):
    type: Literal["FeatureCollection"]
    properties: PathCheckSummary
    features: list[RouteFeature] = Field(
        description="each leg (role leg, its straight segment) then its detour (role detour)"
    )
