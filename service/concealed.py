"""Viewsheds of observers and routes that stay out of their sight, without HTTP.

A route minimises ``time + exposure_weight * exposed time``: the search runs on the
slowness ``slowness * (1 + exposure_weight * visible)``; the answer's cost, travel
time and exposed time are then measured on the real raster along the path found. A
step's exposed part is the half of it spent in each visible cell.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from affine import Affine
from rasterio.io import MemoryFile

from service import queries
from service.coords import normalise_crs, point_to_cell
from service.engine.grid import Grid
from service.engine.viewshed import add_viewshed, exposed_grid, window_of
from service.engine.waypoints import safe_waypoints
from service.errors import InvalidInput, RequestTooLarge
from service.rasters import require_elevation

#: Sight-line samples one request may cost (window cells x reach in cells, summed over
#: observers): about a second of one core.
MAX_VIEWSHED_SAMPLES = 200_000_000
#: Cells a viewshed GeoTIFF may hold (the window around the observers' ranges).
MAX_VIEWSHED_TIFF_CELLS = 16_000_000


@dataclass(frozen=True)
class Observer:
    point: Sequence[float]
    eye_height_m: float = 2.0
    target_height_m: float = 2.0
    range_m: float = 3000.0


@dataclass(frozen=True)
class Visibility:
    visible: np.ndarray  # bool, the raster's shape
    window: tuple[int, int, int, int]  # rows and cols holding every observer's range
    observers: list[dict]


def visibility(raster, observers: Sequence[Observer], crs: str | None,
               max_window_cells: int | None = None) -> Visibility:
    """The union of the observers' viewsheds (raises NoElevation, InvalidInput, ...)."""
    elevation = require_elevation(raster, "a viewshed")
    crs = normalise_crs(crs)
    cells = [point_to_cell(raster, o.point, crs, f"observer {i}")
             for i, o in enumerate(observers)]
    windows = [window_of(cell, raster.sampling, o.range_m, raster.shape)
               for cell, o in zip(cells, observers)]
    window = (min(w[0] for w in windows), max(w[1] for w in windows),
              min(w[2] for w in windows), max(w[3] for w in windows))
    rows, cols = window[1] - window[0], window[3] - window[2]
    if max_window_cells is not None and rows * cols > max_window_cells:
        raise RequestTooLarge(
            f"the viewshed window is {rows} x {cols} cells, more than the limit of "
            f"{max_window_cells} a GeoTIFF may hold; use shorter range_m")
    work = sum((w[1] - w[0]) * (w[3] - w[2]) * o.range_m / min(raster.sampling)
               for w, o in zip(windows, observers))
    if work > MAX_VIEWSHED_SAMPLES:
        cell = min(raster.sampling)
        raise RequestTooLarge(
            f"the observers' ranges need about {work:.3g} sight-line samples on raster "
            f"{raster.name!r} ({cell:g} m cells), more than the limit of "
            f"{MAX_VIEWSHED_SAMPLES:.3g}; use shorter range_m (one observer may see about "
            f"{cell * (MAX_VIEWSHED_SAMPLES / 4) ** (1 / 3):.0f} m here) or fewer observers")
    visible = np.zeros(raster.shape, dtype=bool)
    echo = []
    for i, (cell, o) in enumerate(zip(cells, observers)):
        if not np.isfinite(elevation[cell]):
            raise InvalidInput(f"observer {i} stands on a cell of raster {raster.name!r} "
                               "with unknown elevation; move it onto known ground")
        add_viewshed(visible, elevation, cell, raster.sampling, o.eye_height_m,
                     o.target_height_m, o.range_m)
        echo.append({**queries.cell_echo(raster, cell), "ground_m": float(elevation[cell]),
                     "eye_height_m": o.eye_height_m, "target_height_m": o.target_height_m,
                     "range_m": o.range_m})
    return Visibility(visible, window, echo)


def viewshed(raster, observers: Sequence[Observer], crs: str | None = None) -> dict:
    """What the observers see: counts, share and area of visible cells, the window."""
    seen = visibility(raster, observers, crs)
    r0, r1, c0, c1 = seen.window
    part = seen.visible[r0:r1, c0:c1]
    count = int(part.sum())
    return {
        "raster": raster.name,
        "crs": raster.crs_name,
        "observers": seen.observers,
        "visible_cells": count,
        "visible_area_m2": count * raster.res_x * raster.res_y,
        "visible_share_of_window": float(part.mean()),
        "window": {"col": c0, "row": r0, "width": c1 - c0, "height": r1 - r0,
                   "bounds": _window_bounds(raster, seen.window)},
        "earth_curvature": False,
    }


def viewshed_geotiff(raster, observers: Sequence[Observer], crs: str | None = None) -> bytes:
    """The visibility mask of the observers' window as a uint8 GeoTIFF (1 = visible)."""
    seen = visibility(raster, observers, crs, MAX_VIEWSHED_TIFF_CELLS)
    r0, r1, c0, c1 = seen.window
    mask = seen.visible[r0:r1, c0:c1].astype(np.uint8)
    t = raster.transform
    profile = {"driver": "GTiff", "width": c1 - c0, "height": r1 - r0, "count": 1,
               "dtype": "uint8", "crs": raster.crs, "compress": "deflate",
               "transform": Affine(t.a, 0.0, t.c + c0 * t.a, 0.0, t.e, t.f + r0 * t.e)}
    with MemoryFile() as memory:
        with memory.open(**profile) as dst:
            dst.write(mask, 1)
            dst.update_tags(COSTRASTERKIT_VIEWSHED=f"raster {raster.name}; 1 = visible")
        return bytes(memory.read())


def concealed_route(raster, start, dest, observers: Sequence[Observer], *, crs=None,
                    exposure_weight=5.0, max_speed_mps=None, corner_cutting=False,
                    slope_distance=False, epsilon_m=None, geojson=False) -> dict:
    """The route minimising ``cost + exposure_weight * exposed cost``, measured for real."""
    seen = visibility(raster, observers, crs)
    ends = queries.locate(raster, start, dest, crs)
    codes, lut = exposed_grid(raster.codes, raster.lut, seen.visible, exposure_weight)
    view, cells, weighted = queries.least_cost_view(
        raster, ends, corner_cutting, slope_distance=slope_distance, grid=Grid(codes, lut))
    lengths = queries.path_lengths(view, cells, slope_distance)
    slow = view.grid.slowness_at(cells[:, 0], cells[:, 1])
    seen_here = seen.visible[cells[:, 0], cells[:, 1]]
    cost = float((lengths * (slow[:-1] + slow[1:]) / 2.0).sum())
    exposed = float((lengths * (slow[:-1] * seen_here[:-1] + slow[1:] * seen_here[1:])
                     / 2.0).sum())
    summary = queries._summary(view, ends, cells, cost, max_speed_mps, corner_cutting,
                               slope_distance)
    speed = max_speed_mps
    summary.update({
        "exposure_weight": exposure_weight,
        "weighted_cost_m": weighted,
        "exposed_cost_m": exposed,
        "exposed_time_s": None if speed is None else exposed / speed,
        "exposed_share": exposed / cost if cost > 0 else float(bool(seen_here[0])),
        "visible_cells_on_path": int(seen_here.sum()),
        "observers": seen.observers,
    })
    xy = queries._path_xy(view, cells)
    if epsilon_m is not None:
        keep = safe_waypoints(cells, xy, epsilon_m, view.no_go, corner_cutting)
        summary.update(epsilon_m=epsilon_m, waypoints=xy[keep].tolist())
    if geojson:
        return queries._feature(view, xy, summary)
    return {**summary, "path": xy.tolist()}


def _window_bounds(raster, window) -> list[float]:
    r0, r1, c0, c1 = window
    t = raster.transform  # north-up: no rotation terms
    x0, y0 = t.c + c0 * t.a, t.f + r0 * t.e
    x1, y1 = t.c + c1 * t.a, t.f + r1 * t.e
    return [min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)]
