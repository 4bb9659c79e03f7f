"""Rasters too large to hold: tiled GeoTIFFs (COGs) read window by window.

A :class:`LazyCostRaster` keeps only the file's georeference open. Each query reads
the window it needs into an in-memory :class:`~service.raster.memory.CostRaster` *piece*
(with an ``offset``), and runs on that: a straight line reads its bounding box; a
least-cost route reads the endpoints' box plus a margin that grows until the path is
proven optimal inside it (:mod:`service.engine.window`), up to ``window_max_cells``
cells — the documented limit of how far apart the endpoints of a route may be.

Costs are uint8 or uint16 (their own lookup codes); GDAL's block cache keeps recently
decoded tiles, and each thread reads through its own dataset handle.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.windows import Window

from service.engine.grid import Grid
from service.engine.router import Route, SearchNeeded
from service.engine.window import window_around, windowed_path
from service.errors import RequestTooLarge
from service.raster.georef import Georeferenced
from service.raster.memory import CostRaster, encode_costs

#: The dtypes a lazily read raster may have (each value is its own lookup code).
LAZY_DTYPES = ("uint8", "uint16")


class LazyCostRaster(Georeferenced):
    """A cost raster on disk, read window by window; the query interface of
    :class:`~service.raster.memory.CostRaster` (``view_around``, ``grid_window``,
    ``fast_path``, ``min_slowness``, ``metadata``) answered from windows."""

    storage = "lazy"
    elevation = None  # windows carry no elevation
    layers = None  # nor layers
    #: Cells around the endpoints' box in the first window (a quarter of their distance
    #: if that is more); each window that cannot prove the path optimal doubles it.
    first_margin = 64

    def __init__(
        self, path: Path, name: str, max_cost: int, window_max_cells: int = 36_000_000
    ) -> None:
        self.path = Path(path)
        self.name = name
        self.source = self.path.name
        self.max_cost = int(max_cost)
        self.window_max_cells = int(window_max_cells)
        with rasterio.open(self.path) as src:
            self._shape = (src.height, src.width)
            self.transform, self.crs, self.nodata = src.transform, src.crs, src.nodata
            self.dtype = src.dtypes[0]
            self.block_shape = tuple(src.block_shapes[0])
            self.overviews = src.overviews(1)
        if self.dtype not in LAZY_DTYPES:
            raise ValueError(f"lazily read rasters must be uint8 or uint16, not {self.dtype}")
        _, self.lut = encode_costs(np.zeros(0, dtype=self.dtype), self.max_cost, self.nodata)
        finite = self.lut[np.isfinite(self.lut)]
        self.min_slowness = float(finite.min()) if finite.size else 1.0
        self._local = threading.local()
        self._lock = threading.Lock()
        self._no_go_share: float | None = None
        self.searches = self.windows_read = self.cells_read = 0

    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    def _dataset(self):
        src = getattr(self._local, "src", None)
        if src is None:
            src = self._local.src = rasterio.open(self.path)
        return src

    def piece(self, window: tuple[int, int, int, int]) -> CostRaster:
        """The cells ``[row0, row1) x [col0, col1)`` as an in-memory raster with an offset."""
        r0, r1, c0, c1 = window
        window = Window(c0, r0, c1 - c0, r1 - r0)
        values = self._dataset().read(1, window=window)
        with self._lock:
            self.windows_read += 1
            self.cells_read += values.size
        t = self.transform  # the window's own: its origin moved to cell (r0, c0)
        moved = Affine(t.a, t.b, t.c + c0 * t.a + r0 * t.b, t.d, t.e, t.f + c0 * t.d + r0 * t.e)
        return CostRaster(
            name=self.name,
            values=values,
            transform=moved,
            crs=self.crs,
            max_cost=self.max_cost,
            nodata=self.nodata,
            source=self.source,
            offset=(r0, c0),
        )

    def view_around(self, start: tuple[int, int], dest: tuple[int, int]) -> CostRaster:
        """The window just holding both cells (the cells of the straight line between them).

        Raises
        ------
        RequestTooLarge
            If that window has more than ``window_max_cells`` cells.
        """
        r0, r1, c0, c1 = window = window_around(start, dest, 0, self.shape)
        if (r1 - r0) * (c1 - c0) > self.window_max_cells:
            raise RequestTooLarge(
                f"the points are {r1 - r0} rows and {c1 - c0} columns apart in raster "
                f"{self.name!r}, which is read window by window; windows are limited to "
                f"{self.window_max_cells} cells (COSTRASTERKIT_WINDOW_MAX_CELLS)"
            )
        return self.piece(window)

    def grid_window(self, window: tuple[int, int, int, int]) -> Grid:
        """The cells ``[row0, row1) x [col0, col1)`` read from the file, as a grid."""
        return self.piece(window).grid

    def fast_path(
        self,
        start: tuple[float, float],
        dest: tuple[float, float],
        corner_cutting: bool,
        *,
        search: bool = True,
        budget: int = 0,
    ) -> tuple[CostRaster, Route]:
        """``(piece, route)``: the 8-neighbour planar least-cost path, proven optimal in the
        window it returns (the route's cells are the piece's).

        ``search`` and ``budget`` as for an in-memory raster: windows are always searched
        (there is no reuse cache), so ``search=False`` raises ``SearchNeeded``.

        Raises
        ------
        NoRoute
            If the start is unreachable from the destination.
        RequestTooLarge
            If no window of ``window_max_cells`` cells proves the path optimal.
        """
        if not search:
            raise SearchNeeded
        pieces: list[CostRaster] = []

        def read(window):
            pieces.append(self.piece(window))
            return pieces[-1].grid

        found = windowed_path(
            read,
            self.shape,
            start,
            dest,
            self.sampling,
            corner_cutting,
            self.min_slowness,
            self.first_margin,
            self.window_max_cells,
        )
        with self._lock:
            self.searches += 1
        route = Route(found.cells, found.cost, found.expanded, "window", points=found.points)
        return pieces[-1], route

    @property
    def no_go_share(self) -> float:
        """Share of NO-GO cells, estimated from the coarsest overview of at least 256 cells
        a side (or a decimated read if the file has no overviews)."""
        if self._no_go_share is None:
            rows, cols = self.shape
            factor = max(1, min(rows, cols) // 256)
            out = (max(1, rows // factor), max(1, cols // factor))
            sample = self._dataset().read(1, out_shape=out)
            self._no_go_share = float(np.isinf(self.lut[sample]).mean())
        return self._no_go_share

    def metadata(self) -> dict:
        return {
            **self.geometry(),
            "dtype": self.dtype,
            "nodata": self.nodata,
            "max_cost": self.max_cost,
            "no_go_share": self.no_go_share,
            "source": self.source,
            "storage": self.storage,
            "has_elevation": False,
            "memory_bytes": 0,
            "land_bounds": None,
            "preprocessing": {
                "state": "off",
                "landmarks": 0,
                "bytes": 0,
                "reason": "lazily read raster: routes search windows",
            },
            "windowed": {
                "block_shape": list(self.block_shape),
                "overviews": self.overviews,
                "window_max_cells": self.window_max_cells,
                "searches": self.searches,
                "windows_read": self.windows_read,
                "cells_read": self.cells_read,
            },
        }
