"""Points in requests -> cells of a raster, and map coordinates -> lon/lat.

A point maps to the cell that contains it (floor of the inverse transform), as
rasterio's ``rowcol`` does; a point exactly on the raster's outer edge belongs to
the edge cell.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from rasterio.crs import CRS
from rasterio.errors import CRSError, RasterioError
from rasterio.warp import transform as warp_transform

from service.engine.placing import own_crs_position
from service.errors import InvalidInput, PointOutsideRaster
from service.raster.georef import Georeferenced

PIXEL = "pixel"
LONLAT = "EPSG:4326"


def normalise_crs(crs: str | None) -> str | None:
    """``None`` (the raster's CRS), ``"pixel"`` or an upper-case ``EPSG:<code>``.

    Raises
    ------
    InvalidInput
        If the value is neither ``pixel`` nor an EPSG code PROJ knows.
    """
    if crs is None:
        return None
    text = crs.strip()
    if text.lower() == PIXEL:
        return PIXEL
    if text.upper().startswith("EPSG:"):
        code = text.upper()
        try:
            _crs(code)
        except CRSError:
            pass
        else:
            return code
    raise InvalidInput(
        f"crs {crs!r} is not understood; use 'EPSG:4326' for [lon, lat], 'pixel' for "
        "[col, row], an EPSG code, or leave it out for the raster's own CRS"
    )


@lru_cache(maxsize=64)
def _crs(code: str) -> CRS:
    return CRS.from_user_input(code)


def _same_crs(raster: Georeferenced, crs: str | None) -> bool:
    return crs is None or _crs(crs) == raster.crs


def to_map(raster: Georeferenced, point: Sequence[float], crs: str | None) -> tuple[float, float]:
    """The point in the raster's CRS (``crs`` already normalised, not ``pixel``).

    Returns ``(nan, nan)`` where PROJ cannot transform the point (e.g. latitude 95°).
    """
    x, y = float(point[0]), float(point[1])
    if _same_crs(raster, crs):
        return x, y
    if crs == LONLAT and not (-180.0 <= x <= 180.0 and -90.0 <= y <= 90.0):
        return math.nan, math.nan
    try:
        xs, ys = warp_transform(_crs(crs), raster.crs, [x], [y])
    except RasterioError:
        return math.nan, math.nan
    return float(xs[0]), float(ys[0])


def point_to_cell(
    raster: Georeferenced, point: Sequence[float], crs: str | None, what: str
) -> tuple[int, int]:
    """The ``(row, col)`` of the cell holding ``point``.

    Raises
    ------
    PointOutsideRaster
        If the point falls outside the raster (message gives bounds or shape).
    """
    return locate_point(raster, point, crs, what)[0]


def locate_point(
    raster: Georeferenced, point: Sequence[float], crs: str | None, what: str
) -> tuple[tuple[int, int], tuple[float, float]]:
    """``((row, col), (x, y))``: the cell holding ``point`` and the point in the raster's
    map coordinates (raises as :func:`point_to_cell`)."""
    rows, cols = raster.shape
    if crs == PIXEL:
        col_f, row_f = float(point[0]), float(point[1])
        col, row = _floor(col_f), _floor(row_f)
        if not (0 <= row < rows and 0 <= col < cols):
            raise PointOutsideRaster(
                f"{what} pixel [{_fmt(col_f)}, {_fmt(row_f)}] is outside raster "
                f"{raster.name!r}: columns 0..{cols - 1}, rows 0..{rows - 1}"
            )
        t = raster.transform
        return (row, col), (t.a * col_f + t.b * row_f + t.c, t.d * col_f + t.e * row_f + t.f)
    x, y = to_map(raster, point, crs)
    col_f, row_f = raster.fractional_cell(x, y)
    col = _floor_on_edge(col_f, cols, _tolerance(x, raster.res_x))
    row = _floor_on_edge(row_f, rows, _tolerance(y, raster.res_y))
    if not (math.isfinite(col_f) and math.isfinite(row_f)) or not (
        0 <= row < rows and 0 <= col < cols
    ):
        given = f"[{_fmt(point[0])}, {_fmt(point[1])}]"
        if not _same_crs(raster, crs):
            where = (
                f"[{_fmt(x)}, {_fmt(y)}] in {raster.crs_name}"
                if math.isfinite(x) and math.isfinite(y)
                else "not transformable"
            )
            given += f" ({crs}; {where})"
        b = ", ".join(_fmt(v) for v in raster.bounds)
        raise PointOutsideRaster(
            f"{what} {given} is outside raster {raster.name!r} bounds [{b}] ({raster.crs_name})"
        )
    return (row, col), (x, y)


def _floor(value: float) -> int:
    return math.floor(value) if math.isfinite(value) else -1


def _tolerance(coordinate: float, res: float) -> float:
    """How far (in cells) rounding of a map coordinate can move a point on an edge."""
    if not math.isfinite(coordinate):
        return 0.0
    return 16 * math.ulp(max(abs(coordinate), 1.0)) / res + 1e-9


def _floor_on_edge(value: float, size: int, tolerance: float) -> int:
    """Floor, except that a map point on an outer edge belongs to the edge cell."""
    if not math.isfinite(value):
        return -1
    if -tolerance <= value < 0:
        return 0
    if size <= value <= size + tolerance:
        return size - 1
    return math.floor(value)


def _fmt(value: float) -> str:
    return f"{float(value):.10g}"


def map_to_lonlat(raster: Georeferenced, xy: np.ndarray) -> np.ndarray:
    """Map coordinates ``(n, 2)`` in the raster's CRS as ``(n, 2)`` lon/lat."""
    if len(xy) == 0:
        return np.empty((0, 2))
    lon, lat = warp_transform(raster.crs, _crs(LONLAT), xy[:, 0].tolist(), xy[:, 1].tolist())
    return np.column_stack((lon, lat))


def point_position(
    raster: Georeferenced, point: Sequence[float], crs: str | None, what: str
) -> tuple[tuple[int, int], tuple[float, float]]:
    """``(cell, position)``: the cell holding ``point`` and the point itself in *centre
    coordinates* ``(row, col)`` (the centre of cell ``(r, c)`` is ``(r, c)``; the cell
    spans half a cell either way). A ``pixel`` point names a cell: its position is that
    cell's centre. A point on the raster's outer edge is kept on the edge of its cell.

    A point in the raster's own CRS (``crs`` None) is placed by one compiled call
    (:func:`~service.engine.placing.own_crs_position`); :func:`point_position_reference`
    is the plain version it is held equal to, and the one that words the error.

    Raises ``PointOutsideRaster`` as :func:`point_to_cell`.
    """
    if crs is None:
        x, y = float(point[0]), float(point[1])
        t = raster.transform
        rows, cols = raster.shape
        r, c, pr, pc = own_crs_position(x, y, t.a, t.c, t.e, t.f, rows, cols)
        if r >= 0:
            return (r, c), (pr, pc)
    return point_position_reference(raster, point, crs, what)


def point_position_reference(
    raster: Georeferenced, point: Sequence[float], crs: str | None, what: str
) -> tuple[tuple[int, int], tuple[float, float]]:
    """:func:`point_position` in plain Python (any CRS; raises with the message)."""
    cell, (x, y) = locate_point(raster, point, crs, what)  # one transform per point
    if crs == PIXEL:
        return cell, (float(cell[0]), float(cell[1]))
    col_f, row_f = raster.fractional_cell(x, y)
    row = min(max(row_f - 0.5, cell[0] - 0.5), math.nextafter(cell[0] + 0.5, -math.inf))
    col = min(max(col_f - 0.5, cell[1] - 0.5), math.nextafter(cell[1] + 0.5, -math.inf))
    return cell, (float(row), float(col))
