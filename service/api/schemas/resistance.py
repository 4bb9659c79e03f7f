"""Resistance over one time step, and batches of them."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field

from service.api.examples import EXAMPLE
from service.api.schemas.common import (
    MAX_THEN,
    MAX_TIME_STEP_S,
    Cell,
    Coordinate,
    Finite,
    PointsRequest,
    ScenarioEcho,
    SnapEcho,
    Speed,
)
from service.api.schemas.objective import ObjectiveEcho, ObjectiveFields


class ResistanceRequest(PointsRequest, ObjectiveFields):
    model_config = ConfigDict(
        json_schema_extra={"examples": [EXAMPLE["resistance"], EXAMPLE["resistance_objective"]]}
    )

    time_step_s: Finite = Field(
        gt=0, le=MAX_TIME_STEP_S, description="length of the simulation time step (s)"
    )
    max_speed_mps: Speed
    path: Literal["least_cost", "straight"] = "least_cost"
    then: list[Coordinate] = Field(
        default_factory=list,
        max_length=MAX_THEN,
        description="way points after destination (same crs), walked in order once the "
        "destination is reached within the step",
    )


class ResistanceResponse(SnapEcho):
    raster: str
    scenario: ScenarioEcho
    crs: str
    path: Literal["least_cost", "straight"]
    corner_cutting: bool
    neighbours: int = Field(8, description="8 or 16 (with knight's moves)")
    slope_distance: bool = False
    objective: ObjectiveEcho | None = Field(
        None, description="the objective's weights the path was sought with (null: time)"
    )
    resistance: float = Field(description="1 - speed_factor; multiply speed by 1 - this")
    speed_factor: float = Field(description="mean_speed_mps / max_speed_mps, 0..1")
    mean_speed_mps: float
    distance_m: float = Field(
        description="distance covered during the time step: the path's length from the "
        "exact start to position"
    )
    time_s: float = Field(description="time used: the step, or less if the path ended")
    position: tuple[float, float] = Field(
        description="the exact point reached, raster CRS (not a cell centre); stopped by "
        "NO-GO: 1 mm short of its edge, inside the last passable cell"
    )
    reached_destination: bool = Field(description="the last way point was reached")
    blocked: bool = Field(description="a NO-GO cell stopped the unit during this step")
    blocked_at: Cell | None = Field(
        description="the cell the unit could not enter: NO-GO, or (diagonal_squeeze) the "
        "cell beyond a diagonal gap between two NO-GO cells"
    )
    blocked_reason: Literal["no_go_cell", "diagonal_squeeze"] | None
    path_cells: int
    start_cell: Cell
    destination_cell: Cell
    waypoints_passed: int = Field(
        description="way points reached during the step: destination, then then[0], ..."
    )
    waypoints_total: int = Field(description="1 + len(then)")
