"""Viewsheds and concealed routes: observers, requests and answers."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from service.api.examples import EXAMPLE
from service.api.schemas.common import (
    Cell,
    CrsField,
    Finite,
    PointsRequest,
    ScenarioEcho,
    ScenarioId,
    SnapFields,
    Speed,
)
from service.api.schemas.objective import MAX_OBSERVERS, ObserverSpec, observers_of
from service.api.schemas.route import (
    AlternativeFields,
    AlternativesFields,
    AlternativesSummary,
    RoutePath,
)
from service.ops.options import Exposure, Objective, Observer, RouteOptions


class ViewshedRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [EXAMPLE["viewshed"]]})

    observers: list[ObserverSpec] = Field(min_length=1, max_length=MAX_OBSERVERS)
    crs: CrsField = None
    scenario: ScenarioId = None
    format: Literal["json", "geotiff"] = "json"

    def observer_list(self) -> tuple[Observer, ...]:
        return observers_of(self.observers)


class ConcealedRequest(PointsRequest, SnapFields, AlternativesFields):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["concealed"]]})

    observers: list[ObserverSpec] = Field(min_length=1, max_length=MAX_OBSERVERS)
    exposure_weight: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = Field(
        5.0, description="the search minimises time + exposure_weight × exposed time"
    )
    max_speed_mps: Speed | None = None
    epsilon_m: Finite | None = Field(
        None, ge=0, description="if given, also the route's way points (RDP tolerance in metres)"
    )
    format: Literal["json", "geojson"] = "json"

    def route_options(self) -> RouteOptions:
        return RouteOptions(
            **self.option_values(),
            alternatives=self.alternatives_options(),
            objective=Objective(
                time=1.0,
                exposure=Exposure(observers_of(self.observers), self.exposure_weight),
                crs=self.crs,
            ),
        )


class ObserverEcho(Cell):
    ground_m: float
    eye_height_m: float
    target_height_m: float
    range_m: float


class ViewshedWindow(BaseModel):
    col: int
    row: int
    width: int
    height: int
    bounds: list[float]


class ViewshedResponse(BaseModel):
    raster: str
    scenario: ScenarioEcho
    crs: str
    observers: list[ObserverEcho]
    visible_cells: int
    visible_area_m2: float
    visible_share_of_window: float
    window: ViewshedWindow = Field(description="cells within reach of some observer's range")
    earth_curvature: bool = Field(description="always false: no curvature or refraction")


class ExposureFields(BaseModel):
    exposure_weight: float
    weighted_cost_m: float = Field(
        description="the search's cost: cost_m + exposure_weight × exposed_cost_m"
    )
    exposed_cost_m: float = Field(description="part of cost_m spent in visible cells")
    exposed_time_s: float | None
    exposed_share: float = Field(description="exposed_cost_m / cost_m: share of the time seen")
    visible_cells_on_path: int


class ConcealedResponse(ExposureFields, RoutePath):
    observers: list[ObserverEcho]
    epsilon_m: float | None = None
    waypoints: list[tuple[float, float]] | None = Field(
        None, description="with epsilon_m: way points; no straight leg between them crosses NO-GO"
    )


class ConcealedAlternative(AlternativeFields, ExposureFields):
    path: list[tuple[float, float]]


class ConcealedAlternativesResponse(ConcealedResponse, AlternativesSummary):
    alternatives: list[ConcealedAlternative] = Field(description="every route, cheapest first")
