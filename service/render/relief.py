"""``relief.png``: shaded relief (Horn's hillshade) of a raster's elevation layer.

Placed like ``preview.png`` (same frames, same ``X-Bbox``/``X-Crs``), so the map page can
lay it under the costs. A grey PNG with alpha: transparent outside the raster and where
the elevation is unknown.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image

from service.raster.files import require_elevation
from service.raster.memory import CostRaster
from service.render.frame import Frame
from service.render.picture import Picture, encode

#: The sun, as cartographers put it: from the north-west, 45 degrees above the horizon.
AZIMUTH_DEG = 315.0
ALTITUDE_DEG = 45.0


def hillshade(
    elevation: np.ndarray,
    spacing_m: tuple[float, float],
    azimuth_deg: float = AZIMUTH_DEG,
    altitude_deg: float = ALTITUDE_DEG,
    z_factor: float = 1.0,
) -> np.ndarray:
    """Illumination ``0..1`` of each cell of ``elevation`` (rows north to south).

    Horn's (1981) 3 x 3 gradient, edges repeated outward; a cell of unknown (NaN) height
    and its neighbours are NaN.

    Parameters
    ----------
    elevation : (rows, cols) heights in metres.
    spacing_m : ``(dy, dx)``, the row and column steps in metres.

    Examples
    --------
    >>> flat = hillshade(np.zeros((3, 3)), (10.0, 10.0))
    >>> bool(np.allclose(flat, math.sin(math.radians(45))))
    True
    """
    z = np.pad(np.asarray(elevation, dtype=np.float64), 1, mode="edge")
    dy, dx = spacing_m
    a, b, c = z[:-2, :-2], z[:-2, 1:-1], z[:-2, 2:]
    d, f = z[1:-1, :-2], z[1:-1, 2:]
    g, h, i = z[2:, :-2], z[2:, 1:-1], z[2:, 2:]
    dz_dx = ((c + 2 * f + i) - (a + 2 * d + g)) / (8 * dx)  # eastwards
    dz_dy = ((g + 2 * h + i) - (a + 2 * b + c)) / (8 * dy)  # southwards
    slope = np.arctan(z_factor * np.hypot(dz_dx, dz_dy))
    aspect = np.arctan2(dz_dy, -dz_dx)
    zenith = math.radians(90.0 - altitude_deg)
    sun = math.radians((450.0 - azimuth_deg) % 360.0)  # compass -> mathematical angle
    shade = math.cos(zenith) * np.cos(slope) + math.sin(zenith) * np.sin(slope) * np.cos(
        sun - aspect
    )
    shade[np.isnan(z[1:-1, 1:-1])] = np.nan  # Horn skips the centre: unknown stays unknown
    return np.clip(shade, 0.0, 1.0)


def _centres(lo: float, hi: float, pixels: int, extra: int = 0) -> np.ndarray:
    """Fractional cell coordinate of each pixel centre along one axis (``extra`` more
    pixels each side)."""
    step = (hi - lo) / pixels
    return lo + step * (np.arange(-extra, pixels + extra) + 0.5)


def _nearest(elevation: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Heights of the cells under fractional ``rows`` x ``cols``; NaN outside the grid."""
    r, c = np.floor(rows).astype(np.intp), np.floor(cols).astype(np.intp)
    in_r = (r >= 0) & (r < elevation.shape[0])
    in_c = (c >= 0) & (c < elevation.shape[1])
    out = np.full((len(r), len(c)), np.nan, dtype=np.float64)
    out[np.ix_(in_r, in_c)] = elevation[np.ix_(r[in_r], c[in_c])]
    return out


def shade_on(raster: CostRaster, frame: Frame) -> np.ndarray:
    """``(height, width)`` illumination of ``frame``, NaN outside or where unknown.

    Zoomed in (a pixel no larger than a cell), the cells are shaded and each pixel shows
    the cell under its centre; zoomed out, the heights under the pixel centres are shaded
    at the pixel spacing, so the relief stays that of the scale shown.
    """
    elevation = require_elevation(raster, "relief.png")
    minx, miny, maxx, maxy = frame.bbox
    col_lo, row_lo = raster.fractional_cell(minx, maxy)
    col_hi, row_hi = raster.fractional_cell(maxx, miny)
    rows_per_px = (row_hi - row_lo) / frame.height
    cols_per_px = (col_hi - col_lo) / frame.width
    if max(rows_per_px, cols_per_px) <= 1:
        rows = _centres(row_lo, row_hi, frame.height)
        cols = _centres(col_lo, col_hi, frame.width)
        # the cells in view and one more around (their neighbours), shaded once
        r0 = int(np.clip(math.floor(rows[0]) - 1, 0, elevation.shape[0] - 1))
        r1 = int(np.clip(math.floor(rows[-1]) + 2, 1, elevation.shape[0]))
        c0 = int(np.clip(math.floor(cols[0]) - 1, 0, elevation.shape[1] - 1))
        c1 = int(np.clip(math.floor(cols[-1]) + 2, 1, elevation.shape[1]))
        shaded = hillshade(elevation[r0:r1, c0:c1], raster.sampling)
        return _nearest(shaded, rows - r0, cols - c0).astype(np.float32)
    rows = _centres(row_lo, row_hi, frame.height, extra=1)
    cols = _centres(col_lo, col_hi, frame.width, extra=1)
    heights = _nearest(elevation, rows, cols)
    spacing = (rows_per_px * raster.res_y, cols_per_px * raster.res_x)
    return hillshade(heights, spacing)[1:-1, 1:-1].astype(np.float32)


def render(raster: CostRaster, frame: Frame) -> Picture:
    """The PNG (grey + alpha) of the relief on ``frame``.

    Raises
    ------
    NoElevation
        If the raster has no elevation layer.
    """
    shade = shade_on(raster, frame)
    known = np.isfinite(shade)
    grey = np.where(known, np.round(np.nan_to_num(shade) * 255), 0).astype(np.uint8)
    alpha = np.where(known, 255, 0).astype(np.uint8)
    image = Image.fromarray(np.dstack((grey, alpha)))  # (h, w, 2) uint8: mode "LA"
    return encode(image, frame, raster)
