"""What is loaded: raster metadata and the service's health."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class Preprocessing(BaseModel):
    model_config = ConfigDict(extra="allow")

    state: Literal["off", "queued", "running", "ready", "failed"] = Field(
        description="landmark tables for fast exact routing: until ready, routes are "
        "found by plain A* (just as exact, slower on long routes)"
    )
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
    window_max_cells: int = Field(
        description="largest window a route search may read (COSTRASTERKIT_WINDOW_MAX_CELLS)"
    )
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
        None, description="memory: held in RAM; lazy: a tiled GeoTIFF read window by window"
    )
    has_elevation: bool | None = Field(
        None, description="elevation is kept beside the costs (viewsheds, slope_distance)"
    )
    layers: list[str] | None = Field(
        None,
        description="layers an objective may weigh (a raster composed from a layer stack); "
        "null: none",
    )
    memory_bytes: int | None = Field(None, description="bytes held in RAM for this raster")
    land_bounds: list[float] | None = Field(
        None,
        description="[minx, miny, maxx, maxy] of the largest connected passable region (the "
        "map page's first view); null for a raster read window by window or all NO-GO",
    )
    preprocessing: Preprocessing | None = None
    route_cache: RouteCache | None = None
    windowed: Windowed | None = Field(None, description="for lazily read rasters")
    scenarios: dict[str, dict] = Field(
        default_factory=dict,
        description="per scenario: landmarks (base: the raster's tables still bound "
        "exactly; customised: a copy lowered where costs fell; none: plain A*), "
        "cells_changed, bytes held, stale",
    )


class Health(BaseModel):
    model_config = ConfigDict(extra="allow")

    status: Literal["ok"]
    version: str
    rasters: list[str]
    gdal: str
    rasterio: str
