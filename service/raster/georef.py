"""Georeferencing shared by in-memory and lazily read rasters: cells <-> map coordinates."""

from __future__ import annotations

from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from affine import Affine
    from rasterio.crs import CRS


class Georeferenced:
    """Geometry from ``shape``, ``transform`` (north-up Affine) and ``crs``.

    ``offset`` is where cell ``(0, 0)`` lies in the raster this one is a window of
    (``(0, 0)`` for a whole raster): cells are reported to callers in whole-raster
    ``(col, row)`` via :meth:`global_cell`.
    """

    offset: tuple[int, int] = (0, 0)

    if TYPE_CHECKING:  # what a subclass provides
        name: str
        transform: Affine
        crs: CRS

        @property
        def shape(self) -> tuple[int, int]: ...

    @property
    def res_x(self) -> float:
        return abs(self.transform.a)

    @property
    def res_y(self) -> float:
        return abs(self.transform.e)

    @property
    def sampling(self) -> tuple[float, float]:
        """Cell size as ``(res_y, res_x)``: row step first, as scikit-image wants it."""
        return (self.res_y, self.res_x)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        rows, cols = self.shape
        t = self.transform
        xs = (t.c, t.c + t.a * cols)
        ys = (t.f, t.f + t.e * rows)
        return (min(xs), min(ys), max(xs), max(ys))

    def fractional_cell(self, x: float, y: float) -> tuple[float, float]:
        """``(col, row)`` as floats of a map point (north-up grids only)."""
        t = self.transform
        return (x - t.c) / t.a, (y - t.f) / t.e

    @cached_property
    def crs_name(self) -> str:
        """``EPSG:<code>`` if the CRS has one, else its WKT (looked up once: PROJ is slow)."""
        epsg = self.crs.to_epsg()
        return f"EPSG:{epsg}" if epsg else self.crs.to_string()

    def cell_centre(self, row: float, col: float) -> tuple[float, float]:
        """Map coordinates of one cell centre (fractional indices allowed)."""
        t = self.transform
        c, r = col + 0.5, row + 0.5
        return (float(t.a * c + t.b * r + t.c), float(t.d * c + t.e * r + t.f))

    def cell_centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Map coordinates ``(n, 2)`` of cell centres (fractional indices allowed)."""
        t = self.transform
        c = np.asarray(cols, dtype=np.float64) + 0.5
        r = np.asarray(rows, dtype=np.float64) + 0.5
        return np.column_stack((t.a * c + t.b * r + t.c, t.d * c + t.e * r + t.f))

    def global_cell(self, row: int, col: int) -> tuple[int, int]:
        """``(row, col)`` of one of this raster's cells in the whole raster."""
        return int(row) + self.offset[0], int(col) + self.offset[1]

    def geometry(self) -> dict:
        rows, cols = self.shape
        return {
            "name": self.name,
            "crs": self.crs_name,
            "bounds": list(self.bounds),
            "resolution": [self.res_x, self.res_y],
            "shape": [rows, cols],
            "width": cols,
            "height": rows,
        }
