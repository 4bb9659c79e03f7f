"""Route and way points: requests (with alternatives) and answers."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from service.api.examples import EXAMPLE
from service.api.schemas.common import (
    Cell,
    Finite,
    Format,
    PointsRequest,
    RouteFeature,
    ScenarioEcho,
    SnapEcho,
    Speed,
)
from service.api.schemas.objective import ObjectiveFields, ObjectiveTerms
from service.ops.options import Alternatives, RouteOptions

MAX_ALTERNATIVES = 5


class AlternativesFields(BaseModel):
    alternatives: int = Field(
        1,
        ge=1,
        le=MAX_ALTERNATIVES,
        description="routes wanted (1..5): the optimum and up to k - 1 others, cheapest first",
    )
    max_stretch: Finite = Field(
        1.3, ge=1.0, le=10.0, description="largest cost of an alternative / optimum"
    )
    max_shared: Finite = Field(
        0.5, ge=0.0, le=1.0, description="largest share of length two routes may have in common"
    )
    corridor_cells: int = Field(
        3,
        ge=0,
        le=50,
        description="cells either side of a route within which "
        "another route's steps count as shared",
    )

    def alternatives_options(self) -> Alternatives:
        return Alternatives(
            count=self.alternatives,
            max_stretch=self.max_stretch,
            max_shared=self.max_shared,
            corridor_cells=self.corridor_cells,
        )


class RouteRequest(PointsRequest, ObjectiveFields, AlternativesFields):
    model_config = ConfigDict(
        json_schema_extra={"examples": [EXAMPLE["route"], EXAMPLE["route_objective"]]}
    )

    max_speed_mps: Speed | None = None
    format: Format = "json"

    def route_options(self) -> RouteOptions:
        return RouteOptions(**self.option_values(), alternatives=self.alternatives_options())


class WaypointsRequest(RouteRequest):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["waypoints"]]})

    epsilon_m: Finite = Field(12.5, ge=0, description="way-point tolerance in metres (RDP)")


class RouteSummary(SnapEcho):
    raster: str
    scenario: ScenarioEcho
    crs: str
    corner_cutting: bool
    neighbours: int = Field(8, description="8 or 16 (with knight's moves)")
    slope_distance: bool = False
    cost_m: float = Field(
        description="GO-equivalent metres: each segment's length in every cell it crosses "
        "times 1/(1-r), the partial first and last pieces included"
    )
    travel_time_s: float | None = Field(description="cost_m / max_speed_mps, if a speed given")
    length_m: float = Field(description="length of the path from the exact start point")
    mean_resistance: float = Field(description="1 - length_m / cost_m")
    cell_count: int
    start_cell: Cell
    destination_cell: Cell


class ObjectiveAnswer(BaseModel):
    objective: ObjectiveTerms | None = Field(
        None, description="with an objective: its weights, total and each term; else null"
    )


class RoutePath(RouteSummary):
    path: list[tuple[float, float]] = Field(
        description="the exact start, the cell centres between, the exact destination"
    )


class RouteResponse(ObjectiveAnswer, RoutePath):
    pass


class WaypointsResponse(ObjectiveAnswer, RouteSummary):
    epsilon_m: float
    waypoints: list[tuple[float, float]] = Field(
        description="from the exact start to the exact destination; no straight leg crosses NO-GO"
    )


class AlternativeFields(BaseModel):
    cost_m: float = Field(description="cost on the real raster (never a penalised one)")
    travel_time_s: float | None
    length_m: float
    mean_resistance: float
    cell_count: int
    shared_share: float = Field(
        description="largest share of length in common with a "
        "cheaper route, of either route's length as "
        "max_shared judges it (0 for the optimum)"
    )


class RouteAlternative(ObjectiveAnswer, AlternativeFields):
    path: list[tuple[float, float]]


class WaypointsAlternative(ObjectiveAnswer, AlternativeFields):
    waypoints: list[tuple[float, float]]


class AlternativesSummary(BaseModel):
    alternatives_requested: int
    max_stretch: float
    max_shared: float
    corridor_cells: int
    alternatives_note: str | None = Field(
        description="why fewer routes than requested came back (null if all did)"
    )
    searches: int = Field(description="searches run (the optimum's included)")


class RouteAlternativesResponse(RouteResponse, AlternativesSummary):
    alternatives: list[RouteAlternative] = Field(description="every route, cheapest first")


class WaypointsAlternativesResponse(WaypointsResponse, AlternativesSummary):
    alternatives: list[WaypointsAlternative] = Field(description="every route, cheapest first")


class RouteFeatureCollection(BaseModel):
    type: Literal["FeatureCollection"]
    features: list[RouteFeature] = Field(
        description="one per route, cheapest first; properties carry rank and costs"
    )
    properties: dict = Field(
        description="the optimum's summary and the alternatives' options and note"
    )


# -- viewsheds and concealed routes ---------------------------------------------------
