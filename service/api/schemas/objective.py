"""What a route minimises: the ``objective`` field of route-taking requests, and its echo."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, StringConstraints

from service.api.schemas.common import Coordinate, SnapFields
from service.ops.options import Exposure, Objective, Observer

#: At most this many observers a request.
MAX_OBSERVERS = 16
#: At most this many layer terms an objective.
MAX_LAYER_TERMS = 32

Metres = Annotated[float, Field(ge=0, le=10_000, allow_inf_nan=False)]
Weight = Annotated[float, Field(ge=-1000, le=1000, allow_inf_nan=False)]
LayerName = Annotated[str, StringConstraints(pattern=r"^[a-z0-9_-]{1,64}$")]


class ObserverSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    point: Coordinate
    eye_height_m: Metres = Field(2.0, description="eye above the ground (m)")
    target_height_m: Metres = Field(
        2.0, description="height above ground of what is looked for (m)"
    )
    range_m: Annotated[float, Field(gt=0, le=100_000, allow_inf_nan=False)] = Field(
        3000.0, description="farthest cell centre seen (m)"
    )


def observers_of(specs: list[ObserverSpec]) -> tuple[Observer, ...]:
    """The operations' observers from the request's."""
    return tuple(
        Observer(tuple(o.point), o.eye_height_m, o.target_height_m, o.range_m) for o in specs
    )


class ExposureTerm(BaseModel):
    model_config = ConfigDict(extra="forbid")

    weight: Weight = Field(5.0, description="weight of the time some observer sees the unit")
    observers: list[ObserverSpec] = Field(
        min_length=1, max_length=MAX_OBSERVERS, description="points in the request's crs"
    )


OBJECTIVE_DESCRIPTION = (
    "what the least-cost path minimises: time x travel time + exposure.weight x time seen "
    "by the observers + layer weight x time-integral of each named layer (forest density "
    "0..1, slope in degrees, a feature class 0/1; GET /rasters/{name} lists a raster's "
    "layers). Each passable cell's slowness is multiplied by time + exposure.weight x seen "
    "+ sum of layer weight x layer value, which must stay > 0 on every cell the route may "
    "use (422 invalid_objective). Omit for time alone"
)


class ObjectiveSpec(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"time": 1, "layer": {"forest": -0.3}}]},
    )

    time: Weight = Field(1.0, description="weight of travel time")
    exposure: ExposureTerm | None = Field(None, description="time seen by observers")
    layer: dict[LayerName, Weight] = Field(
        default_factory=dict,
        max_length=MAX_LAYER_TERMS,
        description="layer name -> weight (negative: seek the layer, positive: avoid it)",
    )

    def objective(self, crs: str | None) -> Objective:
        exposure = None
        if self.exposure is not None:
            exposure = Exposure(observers_of(self.exposure.observers), self.exposure.weight)
        return Objective(self.time, exposure, tuple(self.layer.items()), crs)


class ObjectiveFields(SnapFields):
    """The route options with snapping and an objective."""

    objective: ObjectiveSpec | None = Field(None, description=OBJECTIVE_DESCRIPTION)

    def option_values(self) -> dict:
        crs = getattr(self, "crs", None)
        made = None if self.objective is None else self.objective.objective(crs)
        return {**super().option_values(), "objective": made}


class ObjectiveEcho(BaseModel):
    time: float
    exposure_weight: float | None = Field(description="null without an exposure term")
    layer: dict[str, float]


class ObjectiveTerms(ObjectiveEcho):
    cost_m: float = Field(
        description="the minimised objective (GO-equivalent metres): time x time_cost_m + "
        "exposure_weight x exposed_cost_m + sum of layer weight x layer_cost_m"
    )
    total_s: float | None = Field(description="cost_m / max_speed_mps, if a speed given")
    time_cost_m: float = Field(
        description="the route's cost on the real raster (the answer's cost_m)"
    )
    time_s: float | None = Field(description="travel time, if a speed given")
    exposed_cost_m: float | None = Field(description="part of time_cost_m spent in seen cells")
    exposed_time_s: float | None = Field(description="time seen, if a speed given")
    layer_cost_m: dict[str, float] = Field(
        description="per layer: the time-integral of its value along the route (m)"
    )
    layer_time_s: dict[str, float | None] = Field(
        description="the same in seconds, if a speed given (e.g. forest: seconds in forest, "
        "weighted by density)"
    )
