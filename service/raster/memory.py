"""A cost raster held in memory: :class:`CostRaster`.

A cost raster holds integers ``0..max_cost``; resistance is ``value / max_cost``;
``value >= max_cost`` and nodata are NO-GO. In memory we keep the integers as they
are on disk, a NO-GO mask, and for the engine a compact grid: one small code a cell
(the values themselves when they are uint8 or uint16) and a lookup table of the
*slowness* ``1 / (1 - r)`` per code (``inf`` on NO-GO) — a byte or two a cell, where a
float64 slowness array would take eight.
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from affine import Affine
from rasterio.crs import CRS
from scipy import ndimage

from service.engine.grid import Grid, code_dtype
from service.engine.router import Route, Router, RouterConfig
from service.engine.segments import cell_of
from service.errors import NoRoute, RasterLoadError
from service.raster.derived import DerivedCache
from service.raster.georef import Georeferenced
from service.raster.stacklayers import StackLayers

DEFAULT_MAX_COST = 90
NAME_PATTERN = re.compile(r"^[a-z0-9_-]+$")

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)


@dataclass(eq=False)
class CostRaster(Georeferenced):
    """One cost raster: the integer grid, its georeference and derived arrays.

    ``offset`` is non-zero for a window of a lazily read raster (:mod:`.lazy`);
    ``routing`` configures its :attr:`router` (caches and landmark preprocessing).
    """

    storage = "memory"

    name: str
    values: np.ndarray
    transform: Affine
    crs: CRS
    max_cost: int
    nodata: float | None = None
    source: str = ""
    offset: tuple[int, int] = (0, 0)
    #: Ground height (m) per cell, float32 on the same grid, NaN where unknown; or None.
    elevation: np.ndarray | None = field(default=None, repr=False)
    routing: RouterConfig = field(default_factory=RouterConfig, repr=False)
    #: The layer stack's layers an objective may weigh (composed rasters), or None.
    layers: StackLayers | None = field(default=None, repr=False)
    no_go: np.ndarray = field(init=False, repr=False)
    codes: np.ndarray = field(init=False, repr=False)
    lut: np.ndarray = field(init=False, repr=False)
    _labels: dict[bool, np.ndarray] = field(default_factory=dict, init=False, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)

    def __post_init__(self) -> None:
        self.codes, self.lut = encode_costs(self.values, self.max_cost, self.nodata)
        self.no_go = np.isinf(self.lut)[self.codes]
        if self.elevation is not None and self.elevation.shape != self.values.shape:
            raise RasterLoadError(
                f"raster {self.name!r}: elevation has shape {self.elevation.shape}, the cost "
                f"raster {self.values.shape}; they must share one grid"
            )

    @property
    def slowness(self) -> np.ndarray:
        """``1 / (1 - r)`` per cell as float64 (``inf`` on NO-GO), made on each call.

        Eight bytes a cell: for tests and references; the engine reads :attr:`grid`.
        """
        return self.lut[self.codes]

    @cached_property
    def grid(self) -> Grid:
        """The compact grid the engine searches: codes and the slowness table."""
        return Grid(self.codes, self.lut)

    @cached_property
    def router(self) -> Router:
        """Least-cost routing on this raster (caches and preprocessing state)."""
        return Router(self.grid, self.sampling, self.components, self.routing)

    @cached_property
    def derived(self) -> DerivedCache:
        """What requests derived from this raster and reuse (objective grids, their
        routers)."""
        return DerivedCache()

    @property
    def nbytes(self) -> int:
        """Bytes held for this raster (values, codes, mask, labels, landmark tables, what
        requests derived from it)."""
        arrays = [self.values, self.no_go, *self._labels.values()]
        if self.elevation is not None:
            arrays.append(self.elevation)
        if self.codes is not self.values:
            arrays.append(self.codes)
        total = sum(int(a.nbytes) for a in arrays)
        landmarks = self.__dict__.get("router") and self.router.landmarks
        derived = self.__dict__.get("derived")
        total += derived.nbytes if derived is not None else 0
        return total + (landmarks.nbytes if landmarks else 0)

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

    @property
    def no_go_share(self) -> float:
        return float(self.no_go.mean())

    def resistance_at(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Resistance ``r`` of the given cells (1.0 on NO-GO)."""
        values = self.values[rows, cols].astype(np.float64) / self.max_cost
        return np.where(self.no_go[rows, cols], 1.0, values)

    def resistance_of(self, row: int, col: int) -> float:
        """Resistance ``r`` of one cell (1.0 on NO-GO)."""
        if self.no_go[row, col]:
            return 1.0
        return float(self.values[row, col]) / self.max_cost

    def components(self, corner_cutting: bool) -> np.ndarray:
        """Labels of connected passable regions (0 = NO-GO), computed once per mode.

        Without corner cutting a path moves between two cells exactly when they are
        4-connected through passable cells; with it, 8-connectivity decides.
        """
        labels = self._labels.get(corner_cutting)
        if labels is None:
            with self._lock:
                labels = self._labels.get(corner_cutting)
                if labels is None:
                    labels = _label(~self.no_go, _EIGHT if corner_cutting else _FOUR)
                    self._labels[corner_cutting] = labels
        return labels

    def share_components(self, other: CostRaster) -> None:
        """Use ``other``'s component labels: for a raster with the same NO-GO mask."""
        self._labels = other._labels
        self._lock = other._lock

    def components_made(self) -> list[np.ndarray]:
        """The component label arrays computed so far (for memory accounting)."""
        return list(self._labels.values())

    @property
    def min_slowness(self) -> float:
        """The smallest slowness of any passable cell (1.0 if none is)."""
        return self.grid.min_slowness

    def view_around(
        self, start: tuple[int, int], dest: tuple[int, int], max_cells: int = 0
    ) -> CostRaster:
        """The raster a query between two cells runs on: this one, held whole."""
        return self

    def grid_window(self, window: tuple[int, int, int, int]) -> Grid:
        """The cells ``[row0, row1) x [col0, col1)`` as a grid (a copy of their codes)."""
        r0, r1, c0, c1 = window
        return Grid(np.ascontiguousarray(self.codes[r0:r1, c0:c1]), self.lut)

    def fast_path(
        self,
        start: tuple[float, float],
        dest: tuple[float, float],
        corner_cutting: bool,
        *,
        search: bool = True,
        budget: int = 0,
        window_max_cells: int = 0,
    ) -> tuple[CostRaster, Route]:
        """``(view, route)``: the 8-neighbour planar least-cost path, by the router, between
        two points in centre coordinates (or cells: their centres).

        Raises
        ------
        NoRoute
            At once if the endpoints lie in regions NO-GO separates.
        SearchNeeded, SearchTooLarge
            As :meth:`~service.engine.router.Router.path`.
        """
        labels = self.components(corner_cutting)
        rows, cols = self.shape
        if (
            labels[cell_of(start[0], start[1], rows, cols)]
            != labels[cell_of(dest[0], dest[1], rows, cols)]
        ):
            raise NoRoute(
                f"no route in raster {self.name!r}: start and destination lie in regions "
                "separated by NO-GO cells"
                + ("" if corner_cutting else " (diagonal gaps between NO-GO cells are closed)")
            )
        return self, self.router.path(start, dest, corner_cutting, search, budget)

    def metadata(self) -> dict:
        return {
            **self.geometry(),
            "dtype": str(self.values.dtype),
            "nodata": self.nodata,
            "max_cost": self.max_cost,
            "no_go_share": self.no_go_share,
            "source": self.source,
            "storage": self.storage,
            "has_elevation": self.elevation is not None,
            "layers": None if self.layers is None else self.layers.names,
            "memory_bytes": self.nbytes,
            "land_bounds": self.land_bounds,
            **self.router.stats(),
        }

    @cached_property
    def land_bounds(self) -> list[float] | None:
        """``[minx, miny, maxx, maxy]`` of the largest connected passable region (the
        main land of a coastal raster), or ``None`` when every cell is NO-GO."""
        labels = self.components(False)
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        if sizes.max() == 0:
            return None
        rows = np.flatnonzero((labels == sizes.argmax()).any(axis=1))
        cols = np.flatnonzero((labels == sizes.argmax()).any(axis=0))
        t = self.transform
        xs = (t.c + cols[0] * t.a, t.c + (cols[-1] + 1) * t.a)
        ys = (t.f + rows[0] * t.e, t.f + (rows[-1] + 1) * t.e)
        return [float(min(xs)), float(min(ys)), float(max(xs)), float(max(ys))]


def _label(mask: np.ndarray, structure: np.ndarray) -> np.ndarray:
    labels, count = ndimage.label(mask, structure=structure)
    return labels.astype(code_dtype(count + 1), copy=False)


def encode_costs(values: np.ndarray, max_cost: int, nodata: float | None):
    """``(codes, lut)``: uint8/uint16 values are their own codes; others are ranked."""
    values = np.asarray(values)
    if values.dtype in (np.uint8, np.uint16):
        levels = np.arange(np.iinfo(values.dtype).max + 1, dtype=np.float64)
        codes = np.ascontiguousarray(values)
    else:
        levels, inverse = np.unique(values, return_inverse=True)
        codes = inverse.reshape(values.shape).astype(code_dtype(levels.size))
        levels = levels.astype(np.float64)
    no_go = levels >= max_cost
    if nodata is not None and not np.isnan(nodata):
        no_go |= levels == nodata
    with np.errstate(divide="ignore"):
        lut = 1.0 / (1.0 - np.where(no_go, 0.0, levels) / max_cost)
    lut[no_go] = np.inf
    return codes, lut
