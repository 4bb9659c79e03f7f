"""Request and response bodies of cost distance and isochrones."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from service.api.examples import START
from service.api.schemas.common import (
    MAX_TIME_STEP_S,
    Coordinate,
    CrsField,
    Finite,
    RouteOptionFields,
    ScenarioEcho,
    ScenarioId,
    Speed,
)

#: At most this many source points in one cost-distance request.
MAX_SOURCES = 100
#: At most this many time budgets in one isochrone request.
MAX_BUDGETS = 10
Budget = Annotated[float, Field(gt=0, le=MAX_TIME_STEP_S, allow_inf_nan=False)]

TIFF_RESPONSE: dict[int | str, dict] = {
    200: {
        "content": {"image/tiff": {"schema": {"type": "string", "format": "binary"}}},
        "description": "a single-band GeoTIFF in the raster's CRS, cropped to the window the "
        "search could reach",
    }
}


class _Located(RouteOptionFields):
    """Points in ``crs``, and the options of the search (cost distance runs on the
    8-neighbour planar graph: 16 neighbours or slope distance are refused with 422
    unsupported_combination)."""

    model_config = ConfigDict(extra="forbid")

    crs: CrsField = None
    scenario: ScenarioId = None


class CostDistanceRequest(_Located):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"sources": [START], "max_cost_m": 5000, "output": "cost"}]}
    )

    sources: list[Coordinate] = Field(
        min_length=1, max_length=MAX_SOURCES, description="source points (each cell costs 0)"
    )
    max_cost_m: Finite | None = Field(
        None,
        ge=0,
        description="cost budget in GO-equivalent metres: dearer cells are "
        "nodata, and the output is cropped to what it can reach",
    )
    output: Literal["cost", "direction"] = Field(
        "cost",
        description="cost: float32 accumulated cost (nodata -1); direction: uint8 "
        "back-link codes 0=source 1=E 2=SE 3=S 4=SW 5=W 6=NW 7=N 8=NE "
        "(255 = unreached)",
    )


class IsochroneRequest(_Located):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"point": START, "max_speed_mps": 4, "times_s": [300, 600], "generalize_m": 25}
            ]
        }
    )

    point: Coordinate
    max_speed_mps: Speed
    times_s: list[Budget] = Field(
        min_length=1, max_length=MAX_BUDGETS, description="time budgets (s): one polygon each"
    )
    generalize_m: Finite = Field(
        0.0,
        ge=0,
        le=1_000_000,
        description=("polygon simplification tolerance in map units (0: the exact cell outlines)"),
    )
    format: Literal["geojson", "geotiff"] = Field(
        "geojson",
        description="geojson: a FeatureCollection of polygons; geotiff: the "
        "travel-time raster (float32 seconds, nodata -1)",
    )
    coordinates: Literal["lonlat", "map"] = Field(
        "lonlat",
        description="lonlat: polygon coordinates in lon/lat (RFC 7946); map: in "
        "the raster's own CRS (not RFC 7946, for maps drawn in it)",
    )


class IsochroneProperties(BaseModel):
    time_s: float = Field(description="the time budget")
    area_m2: float = Field(description="area of the reachable cells (cells x cell area)")
    cells: int = Field(description="cells reachable within the budget")


class PolygonGeometry(BaseModel):
    type: Literal["Polygon", "MultiPolygon"]
    coordinates: list = Field(
        description="lon/lat rings (RFC 7946), or with `coordinates: map` rings in the raster's CRS"
    )


class IsochroneFeature(BaseModel):
    type: Literal["Feature"]
    geometry: PolygonGeometry
    properties: IsochroneProperties


class OriginCell(BaseModel):
    col: int
    row: int
    x: float
    y: float


class IsochroneCollection(BaseModel):
    type: Literal["FeatureCollection"]
    features: list[IsochroneFeature] = Field(description="one per budget, smallest first")
    raster: str
    scenario: ScenarioEcho
    max_speed_mps: float
    generalize_m: float
    corner_cutting: bool
    neighbours: int
    slope_distance: bool
    coordinates: Literal["lonlat", "map"]
    origin_cell: OriginCell
