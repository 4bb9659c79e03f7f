"""Request fields every resource shares: points, CRS, the route options, cells echoed."""

from __future__ import annotations

from contextvars import ContextVar
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from service.ops.options import RouteOptions
from service.raster.coords import normalise_crs

Finite = Annotated[float, Field(allow_inf_nan=False)]

#: Scenario and obstacle ids.
ID_PATTERN = r"^[a-z0-9_-]{1,64}$"

#: The scenario the current request runs on (set by the raster dependency), so that
#: every answer echoes it without the operations knowing scenarios exist.
CURRENT_SCENARIO: ContextVar[str | None] = ContextVar("scenario", default=None)


def current_scenario() -> str | None:
    return CURRENT_SCENARIO.get()


def with_scenario(answer):
    """A GeoJSON answer with the scenario in its properties (JSON answers get it from
    their models' defaults)."""
    if isinstance(answer, dict) and answer.get("type") in ("Feature", "FeatureCollection"):
        answer["properties"] = {**answer.get("properties", {}), "scenario": current_scenario()}
    return answer


ScenarioId = Annotated[
    str | None,
    Field(
        description="answer on this scenario of the raster (its obstacles applied); "
        "omit for the raster as loaded (404 scenario_not_found if unknown)",
        pattern=ID_PATTERN,
        examples=[None],
    ),
]

#: The echo of the scenario in an answer.
ScenarioEcho = Annotated[
    str | None,
    Field(
        default_factory=current_scenario,
        description="the scenario answered on (null: the raster as loaded)",
    ),
]


Coordinate = Annotated[
    tuple[Finite, Finite],
    Field(
        description="[x, y] in the raster's CRS, [lon, lat] with crs EPSG:4326, "
        "[col, row] with crs pixel"
    ),
]


CrsField = Annotated[
    str | None,
    Field(
        description="CRS of the request's points: omit for the raster's own, 'EPSG:4326' "
        "for [lon, lat], 'pixel' for [col, row], or another EPSG code",
        max_length=32,
    ),
    AfterValidator(normalise_crs),
]


CornerCutting = Annotated[
    bool,
    Field(description="allow diagonal steps between two NO-GO cells (scikit-image's rule)"),
]


Format = Literal["json", "geojson", "png"]


Neighbours = Annotated[
    Literal[8, 16],
    Field(
        description="8: king's moves; 16: also knight's moves (±1, ±2), charged over the four "
        "cells they cross and blocked where one is NO-GO (GRASS r.cost -k)"
    ),
]


SlopeDistance = Annotated[
    bool,
    Field(
        description="3-D step lengths sqrt(s² + dz²) over the raster's elevation "
        "(422 no_elevation without one)"
    ),
]
#: Speeds the model makes sense for: 1 mm/s (a crawl) to 1 km/s (far past any vehicle).
MIN_SPEED_MPS, MAX_SPEED_MPS = 0.001, 1000.0


#: A time step up to ~11.6 days.
MAX_TIME_STEP_S = 1_000_000.0


#: Way points a resistance request may list after its destination.
MAX_THEN = 1000


Speed = Annotated[
    float,
    Field(
        ge=MIN_SPEED_MPS,
        le=MAX_SPEED_MPS,
        allow_inf_nan=False,
        description="unit top speed on GO ground (m/s)",
    ),
]


class PointsRequest(BaseModel):
    """A start and a destination, in the raster's CRS or ``crs``."""

    model_config = ConfigDict(extra="forbid")

    start: Coordinate
    destination: Coordinate
    crs: CrsField = None
    scenario: ScenarioId = None


class RouteOptionFields(BaseModel):
    """The options of a least-cost search, as request fields; :meth:`route_options` makes
    the one options object the operations take."""

    corner_cutting: CornerCutting = False
    neighbours: Neighbours = 8
    slope_distance: SlopeDistance = False

    def option_values(self) -> dict:
        """The :class:`RouteOptions` keywords these fields give."""
        return {
            "corner_cutting": self.corner_cutting,
            "neighbours": self.neighbours,
            "slope_distance": self.slope_distance,
        }

    def route_options(self) -> RouteOptions:
        return RouteOptions(**self.option_values())


SNAP_DESCRIPTION = (
    "move an endpoint that lies in NO-GO, or in a region the other endpoint cannot reach, "
    "to the nearest cell it can use (nearest by distance from the point to the cell); "
    "the answer's snapped_start / snapped_destination say where. Off: endpoint_no_go / "
    "no_route as before. On resistance only the destination moves (a start in NO-GO: "
    "resistance 1), and only for least-cost paths"
)
SNAP_MAX_DESCRIPTION = (
    "farthest an endpoint may be snapped (m); default three of the raster's larger cell "
    "size; farther: no_route naming the distance"
)


class SnapFields(RouteOptionFields):
    """The route options with snapping, for requests between two (or more) points."""

    snap: bool = Field(False, description=SNAP_DESCRIPTION)
    snap_max_m: Finite | None = Field(None, ge=0, description=SNAP_MAX_DESCRIPTION)

    def option_values(self) -> dict:
        return {**super().option_values(), "snap": self.snap, "snap_max_m": self.snap_max_m}


class Snap(BaseModel):
    point: tuple[float, float] = Field(
        description="the point used: the snapped cell's point nearest the given one, 1 mm "
        "inside its edges (raster CRS)"
    )
    distance_m: float = Field(description="from the given point to the point used")
    col: int = Field(description="the snapped cell")
    row: int


class SnapEcho(BaseModel):
    snapped_start: Snap | None = Field(None, description="where the start was snapped, if it was")
    snapped_destination: Snap | None = Field(
        None, description="where the destination was snapped, if it was"
    )


class Cell(BaseModel):
    col: int
    row: int
    x: float = Field(description="cell-centre x in the raster's CRS")
    y: float = Field(description="cell-centre y in the raster's CRS")
    resistance: float


class GeoJSONLineString(BaseModel):
    type: Literal["LineString"]
    coordinates: list[tuple[float, float]]


class RouteFeature(BaseModel):
    type: Literal["Feature"]
    geometry: GeoJSONLineString
    properties: dict
