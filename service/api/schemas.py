"""Request and response bodies."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from service.api.examples import EXAMPLE

Finite = Annotated[float, Field(allow_inf_nan=False)]
Coordinate = Annotated[
    tuple[Finite, Finite],
    Field(description="[x, y] in the raster's CRS, [lon, lat] with crs EPSG:4326, "
                      "[col, row] with crs pixel"),
]
CrsField = Annotated[
    str | None,
    Field(description="CRS of start/destination: omit for the raster's own, 'EPSG:4326' "
                      "for [lon, lat], 'pixel' for [col, row], or another EPSG code",
          max_length=32),
]
CornerCutting = Annotated[
    bool,
    Field(description="allow diagonal steps between two NO-GO cells (scikit-image's rule)"),
]
Format = Literal["json", "geojson", "png"]
Neighbours = Annotated[Literal[8, 16], Field(
    description="8: king's moves; 16: also knight's moves (±1, ±2), charged over the four "
                "cells they cross and blocked where one is NO-GO (GRASS r.cost -k)")]
SlopeDistance = Annotated[
    bool,
    Field(description="3-D step lengths sqrt(s² + dz²) over the raster's elevation "
                      "(422 no_elevation without one)"),
]
#: Speeds the model makes sense for: 1 mm/s (a crawl) to 1 km/s (far past any vehicle).
MIN_SPEED_MPS, MAX_SPEED_MPS = 0.001, 1000.0
#: A time step up to ~11.6 days.
MAX_TIME_STEP_S = 1_000_000.0
#: Way points a resistance request may list after its destination.
MAX_THEN = 1000
Speed = Annotated[float, Field(ge=MIN_SPEED_MPS, le=MAX_SPEED_MPS, allow_inf_nan=False,
                               description="unit top speed on GO ground (m/s)")]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")

    start: Coordinate
    destination: Coordinate
    crs: CrsField = None

    @field_validator("crs")
    @classmethod
    def _crs_known(cls, value: str | None) -> str | None:
        from service.coords import normalise_crs

        return normalise_crs(value)


class LineRequest(_Request):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["line"]]})


# -- alternatives (issue 7, item 1) -------------------------------------------------
MAX_ALTERNATIVES = 5


class AlternativesOptions(BaseModel):
    alternatives: int = Field(1, ge=1, le=MAX_ALTERNATIVES,
                              description="routes wanted (1..5): the optimum and up to "
                                          "k - 1 others, cheapest first")
    max_stretch: Finite = Field(1.3, ge=1.0, le=10.0,
                                description="largest cost of an alternative / optimum")
    max_shared: Finite = Field(0.5, ge=0.0, le=1.0,
                               description="largest share of length two routes may have "
                                           "in common")
    corridor_cells: int = Field(3, ge=0, le=50,
                                description="cells either side of a route within which "
                                            "another route's steps count as shared")


class RouteRequest(_Request, AlternativesOptions):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["route"]]})

    max_speed_mps: Speed | None = None
    corner_cutting: CornerCutting = False
    format: Format = "json"
    neighbours: Neighbours = 8
    slope_distance: SlopeDistance = False

    @model_validator(mode="after")
    def _png_is_planar(self):
        if self.slope_distance and self.format == "png":
            raise ValueError("format png draws planar routes only; drop slope_distance")
        return self


class WaypointsRequest(RouteRequest):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["waypoints"]]})

    epsilon_m: Finite = Field(12.5, ge=0, description="way-point tolerance in metres (RDP)")


class ResistanceRequest(_Request):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["resistance"]]})

    time_step_s: Finite = Field(gt=0, le=MAX_TIME_STEP_S,
                                description="length of the simulation time step (s)")
    max_speed_mps: Speed
    path: Literal["least_cost", "straight"] = "least_cost"
    corner_cutting: CornerCutting = False
    # issue 7, item 6: the whole remaining path in one time step
    then: list[Coordinate] = Field(
        default_factory=list, max_length=MAX_THEN,
        description="way points after destination (same crs), walked in order once the "
                    "destination is reached within the step")
    neighbours: Neighbours = 8
    slope_distance: SlopeDistance = False


class ErrorBody(BaseModel):
    detail: str = Field(description="what was wrong, with the offending value")
    code: str = Field(description="stable machine-readable error code")


def error_responses(**described: str) -> dict[int | str, dict]:
    """OpenAPI ``responses`` of an endpoint's errors, all in the one error body: 503 and
    504 (the worker pool) always, 404 unless ``s404=None``, and any given as
    ``s413="what"``, ``s422="what"``."""
    table = {"s404": "raster_not_found", "s503": "overloaded (with Retry-After)",
             "s504": "timeout", **described}
    return {int(k[1:]): {"model": ErrorBody, "description": v}
            for k, v in sorted(table.items()) if v is not None}


class Cell(BaseModel):
    col: int
    row: int
    x: float = Field(description="cell-centre x in the raster's CRS")
    y: float = Field(description="cell-centre y in the raster's CRS")
    resistance: float


class Preprocessing(BaseModel):
    model_config = ConfigDict(extra="allow")

    state: Literal["off", "queued", "running", "ready", "failed"] = Field(
        description="landmark tables for fast exact routing: until ready, routes are "
                    "found by plain A* (just as exact, slower on long routes)")
    landmarks: int = Field(description="landmarks per region (planned or built)")
    bytes: int = Field(description="bytes the landmark tables take")


class RouteCache(BaseModel):
    entries: int = Field(description="search trees kept (one per destination and mode)")
    bytes: int
    max_bytes: int = Field(description="byte budget (COSTRASTERKIT_ROUTE_CACHE_BYTES)")
    hits: int = Field(description="routes read off a kept tree")
    misses: int = Field(description="routes that needed a search")
    resumed: int = Field(description="misses that grew a kept tree instead of starting anew")
    demotions: int = Field(description="trees cut to their path to stay within the budget")
    evictions: int


class Windowed(BaseModel):
    block_shape: list[int] = Field(description="tile size of the file [rows, cols]")
    overviews: list[int] = Field(description="overview decimation factors in the file")
    window_max_cells: int = Field(description="largest window a route search may read "
                                              "(COSTRASTERKIT_WINDOW_MAX_CELLS)")
    searches: int
    windows_read: int
    cells_read: int


class RasterInfo(BaseModel):
    name: str
    crs: str
    bounds: list[float] = Field(description="[minx, miny, maxx, maxy]")
    resolution: list[float] = Field(description="[res_x, res_y] in map units")
    shape: list[int] = Field(description="[rows, cols]")
    width: int
    height: int
    dtype: str
    nodata: float | None
    max_cost: int
    no_go_share: float = Field(description="share of NO-GO cells, 0..1")
    source: str
    storage: Literal["memory", "lazy"] | None = Field(
        None, description="memory: held in RAM; lazy: a tiled GeoTIFF read window by window")
    has_elevation: bool | None = Field(
        None, description="elevation is kept beside the costs (viewsheds, slope_distance)")
    memory_bytes: int | None = Field(None, description="bytes held in RAM for this raster")
    preprocessing: Preprocessing | None = None
    route_cache: RouteCache | None = None
    windowed: Windowed | None = Field(None, description="for lazily read rasters")


class Health(BaseModel):
    model_config = ConfigDict(extra="allow")

    status: Literal["ok"]
    version: str
    rasters: list[str]
    gdal: str
    rasterio: str


class _Summary(BaseModel):
    raster: str
    crs: str
    corner_cutting: bool
    neighbours: int = Field(8, description="8 or 16 (with knight's moves)")
    slope_distance: bool = False
    cost_m: float = Field(description="GO-equivalent metres: MCP_Geometric cost on 1/(1-r)")
    travel_time_s: float | None = Field(description="cost_m / max_speed_mps, if a speed given")
    length_m: float
    mean_resistance: float = Field(description="1 - length_m / cost_m")
    cell_count: int
    start_cell: Cell
    destination_cell: Cell


class RouteResponse(_Summary):
    path: list[tuple[float, float]] = Field(description="cell centres, start to destination")


class WaypointsResponse(_Summary):
    epsilon_m: float
    waypoints: list[tuple[float, float]]


class GeoJSONLineString(BaseModel):
    type: Literal["LineString"]
    coordinates: list[tuple[float, float]]


class RouteFeature(BaseModel):
    type: Literal["Feature"]
    geometry: GeoJSONLineString
    properties: dict


class ResistanceResponse(BaseModel):
    raster: str
    crs: str
    path: Literal["least_cost", "straight"]
    corner_cutting: bool
    neighbours: int = Field(8, description="8 or 16 (with knight's moves)")
    slope_distance: bool = False
    resistance: float = Field(description="1 - speed_factor; multiply speed by 1 - this")
    speed_factor: float = Field(description="mean_speed_mps / max_speed_mps, 0..1")
    mean_speed_mps: float
    distance_m: float = Field(description="distance covered during the time step")
    time_s: float = Field(description="time used: the step, or less if the path ended")
    position: tuple[float, float] = Field(description="point reached, raster CRS")
    reached_destination: bool = Field(description="the last way point was reached")
    blocked: bool = Field(description="a NO-GO cell stopped the unit during this step")
    blocked_at: Cell | None = Field(
        description="the cell the unit could not enter: NO-GO, or (diagonal_squeeze) the "
                    "cell beyond a diagonal gap between two NO-GO cells")
    blocked_reason: Literal["no_go_cell", "diagonal_squeeze"] | None
    path_cells: int
    start_cell: Cell
    destination_cell: Cell
    waypoints_passed: int = Field(
        description="way points reached during the step: destination, then then[0], ...")
    waypoints_total: int = Field(description="1 + len(then)")


class LineResponse(BaseModel):
    raster: str
    crs: str
    cells: list[tuple[int, int]] = Field(description="[col, row] of each cell, in order")
    resistance: list[float]
    length_m: float
    cell_count: int
    passable: bool = Field(description="no cell on the line is NO-GO")
    first_no_go: Cell | None
    start_cell: Cell
    destination_cell: Cell


# -- alternatives (issue 7, item 1) -------------------------------------------------
class _AlternativeFields(BaseModel):
    cost_m: float = Field(description="cost on the real raster (never a penalised one)")
    travel_time_s: float | None
    length_m: float
    mean_resistance: float
    cell_count: int
    shared_share: float = Field(description="largest share of length in common with a "
                                            "cheaper route (0 for the optimum)")


class RouteAlternative(_AlternativeFields):
    path: list[tuple[float, float]]


class WaypointsAlternative(_AlternativeFields):
    waypoints: list[tuple[float, float]]


class _AlternativesSummary(BaseModel):
    alternatives_requested: int
    max_stretch: float
    max_shared: float
    corridor_cells: int
    alternatives_note: str | None = Field(
        description="why fewer routes than requested came back (null if all did)")
    searches: int = Field(description="searches run (the optimum's included)")


class RouteAlternativesResponse(RouteResponse, _AlternativesSummary):
    alternatives: list[RouteAlternative] = Field(description="every route, cheapest first")


class WaypointsAlternativesResponse(WaypointsResponse, _AlternativesSummary):
    alternatives: list[WaypointsAlternative] = Field(description="every route, cheapest "
                                                                 "first")


class RouteFeatureCollection(BaseModel):
    type: Literal["FeatureCollection"]
    features: list[RouteFeature] = Field(description="one per route, cheapest first; "
                                                     "properties carry rank and costs")
    properties: dict = Field(description="the optimum's summary and the alternatives' "
                                         "options and note")
# -- viewsheds and concealed routes ---------------------------------------------------

#: At most this many observers a request.
MAX_OBSERVERS = 16
Metres = Annotated[float, Field(ge=0, le=10_000, allow_inf_nan=False)]


class ObserverSpec(BaseModel):
    model_config = ConfigDict(extra="forbid")

    point: Coordinate
    eye_height_m: Metres = Field(2.0, description="eye above the ground (m)")
    target_height_m: Metres = Field(2.0, description="height above ground of what is "
                                                     "looked for (m)")
    range_m: Annotated[float, Field(gt=0, le=100_000, allow_inf_nan=False)] = Field(
        3000.0, description="farthest cell centre seen (m)")


class ViewshedRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={
        "examples": [EXAMPLE["viewshed"]]})

    observers: list[ObserverSpec] = Field(min_length=1, max_length=MAX_OBSERVERS)
    crs: CrsField = None
    format: Literal["json", "geotiff"] = "json"

    @field_validator("crs")
    @classmethod
    def _crs_known(cls, value: str | None) -> str | None:
        return _Request._crs_known(value)


class ConcealedRequest(_Request):
    model_config = ConfigDict(json_schema_extra={"examples": [EXAMPLE["concealed"]]})

    observers: list[ObserverSpec] = Field(min_length=1, max_length=MAX_OBSERVERS)
    exposure_weight: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = Field(
        5.0, description="the search minimises time + exposure_weight × exposed time")
    max_speed_mps: Speed | None = None
    corner_cutting: CornerCutting = False
    slope_distance: SlopeDistance = False
    epsilon_m: Finite | None = Field(None, ge=0, description="if given, also the route's "
                                     "way points (RDP tolerance in metres)")
    format: Literal["json", "geojson"] = "json"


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
    crs: str
    observers: list[ObserverEcho]
    visible_cells: int
    visible_area_m2: float
    visible_share_of_window: float
    window: ViewshedWindow = Field(description="cells within reach of some observer's range")
    earth_curvature: bool = Field(description="always false: no curvature or refraction")


class ConcealedResponse(RouteResponse):
    exposure_weight: float
    weighted_cost_m: float = Field(description="the search's cost: cost_m + exposure_weight"
                                               " × exposed_cost_m")
    exposed_cost_m: float = Field(description="part of cost_m spent in visible cells")
    exposed_time_s: float | None
    exposed_share: float = Field(description="exposed_cost_m / cost_m: share of the time seen")
    visible_cells_on_path: int
    observers: list[ObserverEcho]
    epsilon_m: float | None = None
    waypoints: list[tuple[float, float]] | None = Field(
        None, description="with epsilon_m: way points; no straight leg between them "
                          "crosses NO-GO")
