"""Cost rasters in memory: :class:`CostRaster`, loading from GeoTIFF, and the registry.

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
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from scipy import ndimage

from service.engine.grid import Grid, code_dtype
from service.errors import NoElevation, RasterLoadError, RasterNotFound
from service.georef import Georeferenced
from service.routing import Router, RoutingOptions

MAX_COST_TAG = "COSTRASTERKIT_MAX_COST"
DEFAULT_MAX_COST = 90
NAME_PATTERN = re.compile(r"^[a-z0-9_-]+$")

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)


@dataclass(eq=False)
class CostRaster(Georeferenced):
    """One cost raster: the integer grid, its georeference and derived arrays.

    ``offset`` is non-zero for a window of a lazily read raster (:mod:`service.lazy`).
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
    no_go: np.ndarray = field(init=False, repr=False)
    codes: np.ndarray = field(init=False, repr=False)
    lut: np.ndarray = field(init=False, repr=False)
    _labels: dict[bool, np.ndarray] = field(default_factory=dict, init=False, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)

    def __post_init__(self) -> None:
        self.codes, self.lut = _encode(self.values, self.max_cost, self.nodata)
        self.no_go = np.isinf(self.lut)[self.codes]
        if self.elevation is not None and self.elevation.shape != self.values.shape:
            raise RasterLoadError(
                f"raster {self.name!r}: elevation has shape {self.elevation.shape}, the cost "
                f"raster {self.values.shape}; they must share one grid")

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
        return Router(self.grid, self.sampling, self.components, RoutingOptions())

    @property
    def nbytes(self) -> int:
        """Bytes held for this raster (values, codes, mask, labels, landmark tables)."""
        arrays = [self.values, self.no_go, *self._labels.values()]
        if self.elevation is not None:
            arrays.append(self.elevation)
        if self.codes is not self.values:
            arrays.append(self.codes)
        total = sum(int(a.nbytes) for a in arrays)
        landmarks = self.__dict__.get("router") and self.router.landmarks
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

    def configure_routing(self, options: RoutingOptions) -> None:
        self.router.configure(options)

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
            "memory_bytes": self.nbytes,
            **self.router.stats(),
        }


def _label(mask: np.ndarray, structure: np.ndarray) -> np.ndarray:
    labels, count = ndimage.label(mask, structure=structure)
    return labels.astype(code_dtype(count + 1), copy=False)


def _encode(values: np.ndarray, max_cost: int, nodata: float | None):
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


# -- loading ------------------------------------------------------------------------


def load_raster(path: Path, default_max_cost: int = DEFAULT_MAX_COST) -> CostRaster:
    """Read one GeoTIFF into a :class:`CostRaster`.

    Raises
    ------
    RasterLoadError
        If the file cannot be read, has no CRS or a geographic one, more than one
        band, a float dtype, negative values, a rotated grid, a bad name or tag.
    """
    path, name, where = _checked_name(path)
    try:
        with rasterio.open(path) as src:
            problem = _shape_problem(src)
            if problem:
                raise RasterLoadError(f"{where}: {problem}")
            values = src.read(1)
            tags = src.tags()
            transform, crs, nodata = src.transform, src.crs, src.nodata
    except rasterio.RasterioIOError as exc:
        raise RasterLoadError(f"{where}: cannot be read as a raster ({exc})") from None
    max_cost = _max_cost(tags, default_max_cost, where)
    valid = values if nodata is None else values[values != nodata]
    if valid.size and valid.min() < 0:
        raise RasterLoadError(
            f"{where}: has negative values (min {valid.min()}); costs must be 0..{max_cost}"
        )
    raster = CostRaster(
        name=name, values=values, transform=transform, crs=crs, max_cost=max_cost,
        nodata=nodata, source=path.name,
    )
    raster.components(False)  # at load time, so the first query does not pay for it
    return raster


def open_raster(path: Path, default_max_cost: int = DEFAULT_MAX_COST,
                lazy_min_cells: int | None = None):
    """Load a GeoTIFF, or open it to be read window by window if it has at least
    ``lazy_min_cells`` cells (:class:`service.lazy.LazyCostRaster`).

    Raises
    ------
    RasterLoadError
        As :func:`load_raster`; and for a large raster that is not uint8 or uint16.
    """
    from service.lazy import LAZY_DTYPES, LazyCostRaster

    path, name, where = _checked_name(path)
    try:
        with rasterio.open(path) as src:
            big = lazy_min_cells is not None and src.width * src.height >= lazy_min_cells
            if not big:
                return load_raster(path, default_max_cost)
            problem = _shape_problem(src)
            if not problem and src.dtypes[0] not in LAZY_DTYPES:
                problem = (f"has dtype {src.dtypes[0]} and {src.width * src.height} cells; "
                           "a raster read window by window must be uint8 or uint16")
            if problem:
                raise RasterLoadError(f"{where}: {problem}")
            max_cost = _max_cost(src.tags(), default_max_cost, where)
    except rasterio.RasterioIOError as exc:
        raise RasterLoadError(f"{where}: cannot be read as a raster ({exc})") from None
    return LazyCostRaster(path, name, max_cost)


def _checked_name(path: Path) -> tuple[Path, str, str]:
    path = Path(path)
    name = path.stem
    where = f"raster file {str(path)!r}"
    if not NAME_PATTERN.match(name):
        raise RasterLoadError(
            f"{where}: the file stem {name!r} is not a valid raster name; "
            "rename it to lower-case letters, digits, '_' or '-'"
        )
    return path, name, where


def _shape_problem(src: rasterio.io.DatasetReader) -> str | None:
    if src.count != 1:
        return f"has {src.count} bands; a cost raster has exactly one"
    if src.crs is None:
        return "has no CRS; assign one (e.g. gdal_edit.py -a_srs EPSG:3006)"
    if src.crs.is_geographic:
        return (
            f"has a geographic CRS ({src.crs.to_string()}); distances must be in metres, "
            "reproject it to a projected CRS (e.g. costrasterkit build --crs EPSG:3006)"
        )
    if not np.issubdtype(np.dtype(src.dtypes[0]), np.integer):
        return f"has dtype {src.dtypes[0]}; cost rasters hold integers 0..max_cost"
    t = src.transform
    if t.b != 0 or t.d != 0:
        return "has a rotated or sheared geotransform; only north-up grids are supported"
    if src.width == 0 or src.height == 0:
        return "is empty"
    return None


def _max_cost(tags: dict, default: int, where: str) -> int:
    raw = tags.get(MAX_COST_TAG)
    if raw is None:
        return default
    try:
        value = int(str(raw).strip())
    except ValueError:
        value = 0
    if value < 1:
        raise RasterLoadError(f"{where}: tag {MAX_COST_TAG}={raw!r} is not a positive integer")
    return value


# -- elevation beside a plain cost raster ---------------------------------------------

ELEVATION_SUFFIX = ".elevation.tif"


def with_elevation(raster, path: Path):
    """``raster`` with the elevation of its sidecar ``<name>.elevation.tif``, if any, else
    of the layer stack ``<name>.layers/elevation.tif`` when that lies on the same grid.

    Raises
    ------
    RasterLoadError
        If the sidecar cannot be read, has not exactly one band, or lies on another grid
        (shape, transform or CRS); or if the raster is read window by window.
    """
    path = Path(path)
    sidecar = path.with_name(path.stem + ELEVATION_SUFFIX)
    stacked = path.with_name(path.stem + ".layers") / "elevation.tif"
    if sidecar.exists():
        if raster.storage != "memory":
            raise RasterLoadError(
                f"elevation sidecar {str(sidecar)!r}: raster {raster.name!r} is read window "
                "by window; elevation is only kept beside rasters held in memory")
        raster.elevation = _read_elevation(sidecar, raster, strict=True)
    elif stacked.exists() and raster.storage == "memory":
        raster.elevation = _read_elevation(stacked, raster, strict=False)
    return raster


def _read_elevation(path: Path, raster, strict: bool) -> np.ndarray | None:
    where = f"elevation sidecar {str(path)!r}"
    try:
        with rasterio.open(path) as src:
            same = (src.shape == raster.shape and src.transform.almost_equals(raster.transform)
                    and src.crs == raster.crs)
            if not same:
                if not strict:
                    return None
                raise RasterLoadError(
                    f"{where} lies on another grid than raster {raster.name!r}: shape "
                    f"{list(src.shape)} vs {list(raster.shape)}, origin "
                    f"[{src.transform.c}, {src.transform.f}] vs [{raster.transform.c}, "
                    f"{raster.transform.f}], resolution {list(src.res)} vs "
                    f"{[raster.res_x, raster.res_y]}, CRS {src.crs} vs {raster.crs}; "
                    "resample it onto the cost raster's grid")
            if src.count != 1:
                raise RasterLoadError(f"{where}: has {src.count} bands; elevation has one")
            heights = src.read(1, masked=True).astype(np.float32).filled(np.nan)
    except rasterio.RasterioIOError as exc:
        raise RasterLoadError(f"{where}: cannot be read as a raster ({exc})") from None
    heights.setflags(write=False)
    return heights


def require_elevation(raster, what: str) -> np.ndarray:
    """The raster's elevation, or :class:`NoElevation` saying why ``what`` needs it."""
    if raster.elevation is None:
        raise NoElevation(
            f"{what} needs elevation, and raster {raster.name!r} has none: compose it from a "
            f"layer stack with elevation.tif, or put {raster.name}{ELEVATION_SUFFIX} (same "
            "grid) beside its GeoTIFF")
    return raster.elevation


def _orphan_sidecar(path: Path, rasters: dict) -> None:
    name = path.name.removesuffix(ELEVATION_SUFFIX)
    if name not in rasters:
        raise RasterLoadError(
            f"elevation sidecar {str(path)!r} has no cost raster {name}.tif beside it")


def _add_composed(rasters: dict, composed: dict, folder: Path) -> None:
    for name, raster in composed.items():
        if name in rasters:
            raise RasterLoadError(
                f"raster folder {str(folder)!r}: {name}.tif and the stack-composed raster "
                f"{name} ({raster.source}) share a name; rename one"
            )
    rasters.update(composed)


class Registry:
    """The loaded rasters by name; lookups raise :class:`RasterNotFound`."""

    def __init__(self, rasters: dict[str, CostRaster],
                 problems: dict[str, str] | None = None) -> None:
        self._rasters = dict(sorted(rasters.items()))
        #: Files left out (``skip`` policy): file name -> why.
        self.problems = dict(problems or {})

    @classmethod
    def from_folder(
        cls, folder: Path, default_max_cost: int = DEFAULT_MAX_COST,
        profiles: Path | None = None, on_bad: str = "refuse",
        lazy_min_cells: int | None = None,
    ) -> Registry:
        """Load every ``*.tif`` and layer stack in ``folder``.

        A ``*.tif`` of ``lazy_min_cells`` cells or more is opened to be read window by
        window (:mod:`service.lazy`) instead of loaded.

        Layer stacks ``*.layers/`` are composed with the profiles of ``profiles``
        (default ``folder/profiles``) into ``<area>-<profile>`` (see :mod:`service.stacks`).
        With ``on_bad="refuse"`` any bad file stops the load; with ``"skip"`` it is left
        out and recorded in :attr:`problems` (but at least one raster must load).

        Raises
        ------
        RasterLoadError
            Missing or empty folder, a bad file (refuse), or nothing loadable (skip).
        """
        folder = Path(folder)
        if not folder.is_dir():
            raise RasterLoadError(f"raster folder {str(folder)!r} does not exist")
        paths = sorted(p for p in folder.glob("*.tif")
                       if not p.name.endswith(ELEVATION_SUFFIX))
        from service.stacks import compose_stack, load_profiles, stack_paths

        stacks = stack_paths(folder)
        if not paths and not stacks:
            raise RasterLoadError(
                f"raster folder {str(folder)!r} holds no *.tif file nor *.layers stack"
            )
        rasters: dict[str, CostRaster] = {}
        problems: dict[str, str] = {}

        def attempt(what: str, load) -> None:
            try:
                load()
            except RasterLoadError as exc:
                if on_bad != "skip":
                    raise
                problems[what] = exc.detail

        for path in paths:
            attempt(path.name, lambda p=path: rasters.__setitem__(
                p.stem, with_elevation(open_raster(p, default_max_cost, lazy_min_cells), p)))
        for path in sorted(folder.glob(f"*{ELEVATION_SUFFIX}")):
            attempt(path.name, lambda p=path: _orphan_sidecar(p, rasters))
        if stacks:
            found: list = []
            attempt("profiles", lambda: found.append(
                load_profiles(profiles or folder / "profiles")))
            for path in stacks if found else ():
                attempt(path.name, lambda p=path: _add_composed(
                    rasters, compose_stack(p, found[0]), folder))
        if not rasters:
            raise RasterLoadError(
                f"raster folder {str(folder)!r}: no usable raster; "
                + "; ".join(problems.values())
            )
        return cls(rasters, problems)

    def names(self) -> list[str]:
        return list(self._rasters)

    def __iter__(self):
        return iter(self._rasters.values())

    def __len__(self) -> int:
        return len(self._rasters)

    def get(self, name: str) -> CostRaster:
        raster = self._rasters.get(name)
        if raster is None:
            known = ", ".join(self._rasters) or "none"
            raise RasterNotFound(f"no raster named {name!r}; loaded rasters: {known}")
        return raster
