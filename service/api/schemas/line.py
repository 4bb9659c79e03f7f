"""The straight line's cells."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from service.api.examples import EXAMPLE
from service.api.schemas.common import Cell, PointsRequest, ScenarioEcho


class LineRequest(PointsRequest):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["line"]]})


class LineResponse(BaseModel):
    raster: str
    scenario: ScenarioEcho
    crs: str
    cells: list[tuple[int, int]] = Field(description="[col, row] of each cell, in order")
    resistance: list[float]
    length_m: float
    cell_count: int
    passable: bool = Field(description="no cell on the line is NO-GO")
    first_no_go: Cell | None
    start_cell: Cell
    destination_cell: Cell
