"""What a picture shows, and the raster sampled onto it.

A :class:`Frame` is a map bbox (the raster's CRS) drawn on ``width x height`` pixels,
north up. :func:`sample_shades` gives each pixel the shade of the *worst* cell it
covers (NO-GO wins), so a one-cell NO-GO wall stays visible however far the picture is
scaled down; scaled up, a pixel shows the cell under its centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from service.errors import InvalidInput, PointOutsideRaster
from service.raster.memory import CostRaster
from service.render.ramp import OUTSIDE_INDEX, shade_of

#: Largest picture side in pixels (width or height).
MAX_SIDE_PX = 4096

Bbox = tuple[float, float, float, float]


@dataclass(frozen=True)
class Frame:
    """A map bbox ``(minx, miny, maxx, maxy)`` drawn on ``width x height`` pixels."""

    bbox: Bbox
    width: int
    height: int

    @property
    def metres_per_px(self) -> float:
        """Map units per pixel along x."""
        return (self.bbox[2] - self.bbox[0]) / self.width

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """Map coordinates ``(n, 2)`` -> pixel coordinates ``(n, 2)`` (x right, y down)."""
        minx, miny, maxx, maxy = self.bbox
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        px = (xy[:, 0] - minx) / (maxx - minx) * self.width
        py = (maxy - xy[:, 1]) / (maxy - miny) * self.height
        return np.column_stack((px, py))


def _fmt(values) -> str:
    return ", ".join(f"{float(v):.10g}" for v in values)


def parse_bbox(text: str) -> Bbox:
    """``"minx,miny,maxx,maxy"`` -> floats, checked finite and ordered.

    Raises
    ------
    InvalidInput
        If there are not four finite numbers with ``minx < maxx`` and ``miny < maxy``.
    """
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise InvalidInput(
            f"bbox: expected four finite numbers minx,miny,maxx,maxy in the raster's CRS "
            f"(got {text!r})"
        )
    minx, miny, maxx, maxy = values
    if not (minx < maxx and miny < maxy):
        raise InvalidInput(f"bbox: needs minx < maxx and miny < maxy (got [{_fmt(values)}])")
    if not (math.isfinite(maxx - minx) and math.isfinite(maxy - miny)):
        raise InvalidInput(f"bbox: its width and height must be finite (got [{_fmt(values)}])")
    return (minx, miny, maxx, maxy)


#: A bbox may be at most this many times the raster's width and height: past that, the
#: raster would be a speck, and cell arithmetic on the bbox could overflow.
MAX_BBOX_PER_RASTER = 1000


def check_bbox(raster: CostRaster, bbox: Bbox) -> None:
    """Raise unless ``bbox`` shares some area with the raster and is not absurdly large.

    Raises
    ------
    PointOutsideRaster
        If ``bbox`` does not intersect the raster.
    InvalidInput
        If it is more than ``MAX_BBOX_PER_RASTER`` times the raster's width or height.
    """
    rminx, rminy, rmaxx, rmaxy = raster.bounds
    minx, miny, maxx, maxy = bbox
    if maxx <= rminx or minx >= rmaxx or maxy <= rminy or miny >= rmaxy:
        raise PointOutsideRaster(
            f"bbox [{_fmt(bbox)}] does not intersect raster {raster.name!r} bounds "
            f"[{_fmt(raster.bounds)}] ({raster.crs_name})"
        )
    limit_x, limit_y = (
        MAX_BBOX_PER_RASTER * (rmaxx - rminx),
        MAX_BBOX_PER_RASTER * (rmaxy - rminy),
    )
    if maxx - minx > limit_x or maxy - miny > limit_y:
        raise InvalidInput(
            f"bbox: {maxx - minx:.6g} x {maxy - miny:.6g} map units is more than "
            f"{MAX_BBOX_PER_RASTER} times raster {raster.name!r} ({rmaxx - rminx:.6g} x "
            f"{rmaxy - rminy:.6g}); ask for a smaller one"
        )


def fit_frame(bbox: Bbox, width: int | None, long_side_px: int) -> Frame:
    """A frame of square pixels on ``bbox``: ``width`` wide, or ``long_side_px`` on its
    longer side when no width is given.

    Raises
    ------
    InvalidInput
        If the width, or the height it implies, is outside ``1 .. MAX_SIDE_PX``.
    """
    bbox = (float(bbox[0]), float(bbox[1]), float(bbox[2]), float(bbox[3]))
    aspect = (bbox[3] - bbox[1]) / (bbox[2] - bbox[0])  # inf or 0 for extreme boxes
    if width is None and aspect > 1:
        return Frame(bbox, max(1, round(long_side_px / aspect)), long_side_px)
    width = long_side_px if width is None else width
    if not 1 <= width <= MAX_SIDE_PX:
        raise InvalidInput(f"width: must be 1..{MAX_SIDE_PX} pixels (got {width})")
    height_px = width * aspect
    if not (math.isfinite(height_px) and round(height_px) <= MAX_SIDE_PX):
        widest = math.floor(MAX_SIDE_PX / aspect)
        hint = (
            f"ask for width <= {widest}"
            if widest >= 1
            else "no width fits, the bbox is too narrow for its height"
        )
        raise InvalidInput(
            f"width: {width} px makes this picture {height_px:.0f} px high, more than the "
            f"limit of {MAX_SIDE_PX}; {hint}"
        )
    return Frame(bbox, width, max(1, round(height_px)))


def _axis(lo: float, hi: float, pixels: int, cells: int):
    """Per pixel along one axis: inside the raster?, first cell it covers; and the slice.

    ``lo``/``hi`` are the frame's edges in fractional cell units.
    """
    edges = lo + (hi - lo) * np.arange(pixels + 1) / pixels
    centres = (edges[:-1] + edges[1:]) / 2
    inside = (centres >= 0) & (centres < cells)
    if not inside.any():
        return inside, None, None
    down = (hi - lo) / pixels >= 1  # each pixel spans a cell or more
    starts = np.floor(edges[:-1] if down else centres)
    starts = np.clip(starts, 0, cells - 1).astype(np.intp)[inside]
    end = int(starts[-1]) + 1
    if down:
        last = np.flatnonzero(inside)[-1]
        end = max(end, min(cells, math.ceil(edges[last + 1])))
    first = int(starts[0])
    return inside, starts - first, slice(first, end)


def sample_shades(raster: CostRaster, frame: Frame) -> np.ndarray:
    """``(height, width)`` shade indices: the worst cell under each pixel.

    Pixels whose centre lies outside the raster get ``OUTSIDE_INDEX``.
    """
    minx, miny, maxx, maxy = frame.bbox
    col_lo, row_lo = raster.fractional_cell(minx, maxy)
    col_hi, row_hi = raster.fractional_cell(maxx, miny)
    rows, cols = raster.shape
    in_x, at_x, cut_x = _axis(col_lo, col_hi, frame.width, cols)
    in_y, at_y, cut_y = _axis(row_lo, row_hi, frame.height, rows)
    out = np.full((frame.height, frame.width), OUTSIDE_INDEX, dtype=np.uint8)
    if cut_x is None or cut_y is None:
        return out
    # Reduce the raw integers (max) and the NO-GO mask (any) before colouring: no
    # float copy of a large window is ever made.
    values = raster.values[cut_y, cut_x]
    no_go = raster.no_go[cut_y, cut_x]
    values = np.maximum.reduceat(np.maximum.reduceat(values, at_x, axis=1), at_y, axis=0)
    no_go = np.logical_or.reduceat(np.logical_or.reduceat(no_go, at_x, axis=1), at_y, axis=0)
    out[np.ix_(in_y, in_x)] = shade_of(values, no_go, raster.max_cost)
    return out
