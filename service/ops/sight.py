"""Viewsheds of observers, without HTTP: a summary, or the visibility mask as GeoTIFF.

(A route that keeps out of their sight is a route with ``RouteOptions.exposure``, in
:mod:`service.ops.route`.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from affine import Affine
from rasterio.io import MemoryFile

from service.ops.options import Limits, Observer
from service.ops.visibility import visibility


def viewshed(raster, observers: Sequence[Observer], crs: str | None, limits: Limits) -> dict:
    """What the observers see: counts, share and area of visible cells, the window."""
    seen = visibility(raster, observers, crs, limits)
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
        "window": {
            "col": c0,
            "row": r0,
            "width": c1 - c0,
            "height": r1 - r0,
            "bounds": _window_bounds(raster, seen.window),
        },
        "earth_curvature": False,
    }


def viewshed_geotiff(
    raster, observers: Sequence[Observer], crs: str | None, limits: Limits
) -> bytes:
    """The visibility mask of the observers' window as a uint8 GeoTIFF (1 = visible)."""
    seen = visibility(raster, observers, crs, limits, limits.viewshed_tiff_max_cells)
    r0, r1, c0, c1 = seen.window
    mask = seen.visible[r0:r1, c0:c1].astype(np.uint8)
    t = raster.transform
    profile = {
        "driver": "GTiff",
        "width": c1 - c0,
        "height": r1 - r0,
        "count": 1,
        "dtype": "uint8",
        "crs": raster.crs,
        "compress": "deflate",
        "transform": Affine(t.a, 0.0, t.c + c0 * t.a, 0.0, t.e, t.f + r0 * t.e),
    }
    with MemoryFile() as memory:
        with memory.open(**profile) as dst:
            dst.write(mask, 1)
            dst.update_tags(COSTRASTERKIT_VIEWSHED=f"raster {raster.name}; 1 = visible")
        return bytes(memory.read())


def _window_bounds(raster, window) -> list[float]:
    r0, r1, c0, c1 = window
    t = raster.transform  # north-up: no rotation terms
    x0, y0 = t.c + c0 * t.a, t.f + r0 * t.e
    x1, y1 = t.c + c1 * t.a, t.f + r1 * t.e
    return [min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)]
