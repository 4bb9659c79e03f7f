"""Cost-distance rasters and isochrones, without HTTP: raster + plain arguments -> bytes/dicts.

Both run one multi-source Dijkstra (:mod:`service.engine.costdistance`) on a *window*,
from the exact points (the cells where each joins the graph start at their segments'
costs, so a point's own cell costs 0 only if the point is its centre):
with a cost budget ``C`` every cell of a path costing at most ``C`` lies within
``C / min_slowness`` map units of its source (a step of length ``s`` costs at least
``s * min_slowness``), so the bounding box of the sources grown by that much holds every
such path, and the answer on it is exact. Without a budget the window is the raster.
The window may hold at most ``limits.cost_distance_max_cells`` cells. Cost distance is
offered on the 8-neighbour planar graph (with or without corner cutting); other options
are refused with ``unsupported_combination``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from affine import Affine
from rasterio.features import shapes
from rasterio.io import MemoryFile

from service.engine.costdistance import (
    UNREACHED,
    cost_distance,
    join_near_centres,
    point_sources,
)
from service.errors import CostDistanceTooLarge, EndpointNoGo, UnsupportedCombination
from service.ops.options import Limits, RouteOptions
from service.raster.coords import map_to_lonlat, normalise_crs, point_position

#: ``nodata`` of the float32 rasters (costs and times are never negative).
FLOAT_NODATA = -1.0
DIRECTION_TAGS = {
    "direction_codes": "0=source (straight on to the source point) 1=E 2=SE 3=S 4=SW 5=W "
    "6=NW 7=N 8=NE 255=unreached",
    "direction_meaning": "direction of the first step from the cell back toward its source",
}


class _Field:
    """A window of the raster with its grid, georeference and the sources in it."""

    def __init__(
        self, raster, cells: np.ndarray, budget: float, max_cells: int, points=None
    ) -> None:
        rows, cols = raster.shape
        res_y, res_x = raster.sampling
        if math.isfinite(budget):
            reach = budget / raster.min_slowness
            dr, dc = math.ceil(reach / res_y) + 1, math.ceil(reach / res_x) + 1
            r0, c0 = (int(max(v, 0)) for v in cells.min(axis=0) - (dr, dc))
            r1 = int(min(cells[:, 0].max() + dr + 1, rows))
            c1 = int(min(cells[:, 1].max() + dc + 1, cols))
        else:
            r0, r1, c0, c1 = 0, rows, 0, cols
        size = (r1 - r0) * (c1 - c0)
        if size > max_cells:
            raise CostDistanceTooLarge(
                f"the cost-distance window of raster {raster.name!r} would hold {size} cells "
                f"({r1 - r0} x {c1 - c0}), more than the limit of {max_cells}; "
                "give a smaller max cost (or shorter times) to bound it"
            )
        self.grid = raster.grid_window((r0, r1, c0, c1))
        self.raster = raster
        self.offset = (r0, c0)
        self.sources = cells - np.array([r0, c0])
        # The exact points, in the window's centre coordinates (cells' centres if none).
        self.points = (self.sources if points is None else points - np.array([r0, c0])).astype(
            np.float64
        )
        t = raster.transform  # the window's own: its origin moved to cell (r0, c0)
        self.transform = Affine(
            t.a, t.b, t.c + c0 * t.a + r0 * t.b, t.d, t.e, t.f + c0 * t.d + r0 * t.e
        )

    def cost(self, corner_cutting: bool, budget: float) -> tuple[np.ndarray, np.ndarray]:
        """From the exact points: their entry cells start at their segments' costs."""
        sampling = self.raster.sampling
        seeds, start = point_sources(self.points, self.grid, sampling, corner_cutting)
        cost, back = cost_distance(self.grid, seeds, sampling, corner_cutting, budget, start)
        join_near_centres(self.points, self.grid, sampling, corner_cutting, cost, back, budget)
        return cost, back


def _locate(raster, points: Sequence[Sequence[float]], crs: str | None, what: str):
    """``(cells, points)``: the cells and the exact points in centre coordinates."""
    crs = normalise_crs(crs)
    cells, exact = [], []
    for i, point in enumerate(points):
        label = what if len(points) == 1 else f"{what} {i}"
        cell, at = point_position(raster, point, crs, label)
        cells.append(cell)
        exact.append(at)
    return (
        np.array(cells, dtype=np.int64).reshape(-1, 2),
        np.array(exact, dtype=np.float64).reshape(-1, 2),
    )


def _offered(options: RouteOptions, raster) -> None:
    """Cost distance runs on the 8-neighbour planar graph only: say so for anything else."""
    if options.neighbours != 8 or options.slope_distance:
        asked = ", ".join(
            part
            for part, on in (
                ("neighbours 16", options.neighbours != 8),
                ("slope_distance", options.slope_distance),
            )
            if on
        )
        raise UnsupportedCombination(
            f"cost distance and isochrones on raster {raster.name!r} are computed on the "
            f"8-neighbour planar graph; {asked} is not offered for them"
        )


def _require_passable(field: _Field, what: str, count: int) -> None:
    lut, codes = field.grid.lut, field.grid.codes
    for i, (r, c) in enumerate(field.sources):
        if math.isinf(lut[codes[r, c]]):
            label = what if count == 1 else f"{what} {i}"
            row, col = r + field.offset[0], c + field.offset[1]
            raise EndpointNoGo(
                f"{label} lies in NO-GO cell [col {col}, row {row}] of raster "
                f"{field.raster.name!r}; move it onto passable ground"
            )


def _float_band(values: np.ndarray) -> np.ndarray:
    """float32 with :data:`FLOAT_NODATA` where ``values`` is ``inf`` (5 bytes a cell extra)."""
    band = values.astype(np.float32)
    band[np.isinf(band)] = FLOAT_NODATA
    return band


def _geotiff(field: _Field, band: np.ndarray, nodata: float, tags: dict) -> bytes:
    profile = {
        "driver": "GTiff",
        "width": band.shape[1],
        "height": band.shape[0],
        "count": 1,
        "dtype": band.dtype.name,
        "nodata": nodata,
        "transform": field.transform,
        "compress": "deflate",
    }
    if field.raster.crs is not None:
        profile["crs"] = field.raster.crs
    with MemoryFile() as memory:
        with memory.open(**profile) as dst:
            dst.write(band, 1)
            dst.update_tags(raster=field.raster.name, **tags)
        return memory.read()


def cost_distance_tiff(
    raster,
    sources,
    options: RouteOptions,
    limits: Limits,
    *,
    crs=None,
    max_cost_m=None,
    output="cost",
) -> bytes:
    """A GeoTIFF of accumulated cost (float32, GO-equivalent metres) or back-links (uint8).

    Raises ``PointOutsideRaster``, ``EndpointNoGo``, ``CostDistanceTooLarge`` and
    ``UnsupportedCombination``.
    """
    _offered(options, raster)
    corner_cutting = options.corner_cutting
    budget = math.inf if max_cost_m is None else float(max_cost_m)
    cells, exact = _locate(raster, sources, crs, "source")
    field = _Field(raster, cells, budget, limits.cost_distance_max_cells, exact)
    _require_passable(field, "source", len(cells))
    cost, back = field.cost(corner_cutting, budget)
    tags = {
        "corner_cutting": str(bool(corner_cutting)).lower(),
        "max_cost_m": "none" if max_cost_m is None else repr(budget),
    }
    if output == "direction":
        return _geotiff(field, back, UNREACHED, {**tags, **DIRECTION_TAGS})
    return _geotiff(
        field, _float_band(cost), FLOAT_NODATA, {**tags, "units": "GO-equivalent metres"}
    )


def isochrone(
    raster,
    point,
    options: RouteOptions,
    limits: Limits,
    *,
    max_speed_mps,
    times_s,
    crs=None,
    generalize_m=0.0,
    format="geojson",
    coordinates="lonlat",
):
    """Where a unit from ``point`` can be within each time budget: GeoJSON or a GeoTIFF.

    The reachable set for ``T`` is the cells of accumulated cost ``<= T * max_speed_mps``.
    Polygons are in lon/lat (RFC 7946), or with ``coordinates="map"`` in the raster's own
    CRS (what a map drawn in that CRS needs, with no projection library of its own).
    Raises ``PointOutsideRaster``, ``EndpointNoGo``, ``CostDistanceTooLarge`` and
    ``UnsupportedCombination``.
    """
    _offered(options, raster)
    corner_cutting = options.corner_cutting
    times = sorted({float(t) for t in times_s})
    vmax = float(max_speed_mps)
    cells, exact = _locate(raster, [point], crs, "point")
    field = _Field(raster, cells, times[-1] * vmax, limits.cost_distance_max_cells, exact)
    _require_passable(field, "point", 1)
    cost, _ = field.cost(corner_cutting, times[-1] * vmax)
    if format == "geotiff":
        cost /= vmax
        return _geotiff(
            field,
            _float_band(cost),
            FLOAT_NODATA,
            {
                "units": "seconds",
                "max_speed_mps": repr(vmax),
                "corner_cutting": str(bool(corner_cutting)).lower(),
            },
        )
    cell_area = raster.res_x * raster.res_y
    features = []
    for t in times:
        inside = cost <= t * vmax
        count = int(inside.sum())
        features.append(
            {
                "type": "Feature",
                "geometry": _polygon(field, inside, generalize_m, coordinates == "map"),
                "properties": {"time_s": t, "area_m2": count * cell_area, "cells": count},
            }
        )
    row, col = (int(v) for v in cells[0])
    x, y = raster.cell_centre(row, col)
    return {
        "type": "FeatureCollection",
        "features": features,
        "raster": raster.name,
        "max_speed_mps": vmax,
        "generalize_m": float(generalize_m),
        **options.echo(),
        "coordinates": coordinates,
        "origin_cell": {"col": col, "row": row, "x": x, "y": y},
    }


def reachable_polygon(mask: np.ndarray, transform, generalize_m: float = 0.0):
    """The union of the ``True`` cells as a shapely (Multi)Polygon in map coordinates,
    simplified by ``generalize_m`` (never to nothing)."""
    pieces = [
        shapely.geometry.shape(geom)
        for geom, value in shapes(mask.astype(np.uint8), mask=mask, transform=transform)
        if value
    ]
    exact = shapely.union_all(pieces)
    if generalize_m <= 0:
        return exact
    simple = exact.simplify(generalize_m, preserve_topology=True)
    return exact if simple.is_empty else simple


def _polygon(field: _Field, inside: np.ndarray, generalize_m: float, in_map: bool) -> dict:
    geom = reachable_polygon(inside, field.transform, generalize_m)
    if field.raster.crs is not None and not in_map:
        geom = shapely.transform(geom, lambda xy: map_to_lonlat(field.raster, xy))
    geom = shapely.orient_polygons(geom)  # exteriors counter-clockwise, as RFC 7946 wants
    return shapely.geometry.mapping(geom)


__all__ = ["cost_distance_tiff", "isochrone", "reachable_polygon"]
