"""Cost rasters in memory: :class:`CostRaster`, loading from GeoTIFF, and the registry.

A cost raster holds integers ``0..max_cost``; resistance is ``value / max_cost``;
``value >= max_cost`` and nodata are NO-GO. In memory we keep the integers as they
are on disk plus one float array, the *slowness* ``1 / (1 - r)`` (``inf`` on NO-GO),
which is what the engine integrates.
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from scipy import ndimage

from service.errors import RasterLoadError, RasterNotFound

MAX_COST_TAG = "COSTRASTERKIT_MAX_COST"
DEFAULT_MAX_COST = 90
NAME_PATTERN = re.compile(r"^[a-z0-9_-]+$")

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = ndimage.generate_binary_structure(2, 2)


@dataclass(eq=False)
class CostRaster:
    """One cost raster: the integer grid, its georeference and derived arrays."""

    name: str
    values: np.ndarray
    transform: Affine
    crs: CRS
    max_cost: int
    nodata: float | None = None
    source: str = ""
    no_go: np.ndarray = field(init=False, repr=False)
    slowness: np.ndarray = field(init=False, repr=False)
    _labels: dict[bool, np.ndarray] = field(default_factory=dict, init=False, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)

    def __post_init__(self) -> None:
        values = self.values
        no_go = values >= self.max_cost
        if self.nodata is not None and not np.isnan(self.nodata):
            no_go |= values == self.nodata
        self.no_go = no_go
        resistance = np.where(no_go, 1.0, values.astype(np.float64) / self.max_cost)
        with np.errstate(divide="ignore"):
            slowness = 1.0 / (1.0 - resistance)
        slowness[no_go] = np.inf
        self.slowness = slowness
        self._labels[False] = _label(~no_go, _FOUR)

    # -- geometry -----------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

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

    @property
    def crs_name(self) -> str:
        epsg = self.crs.to_epsg()
        return f"EPSG:{epsg}" if epsg else self.crs.to_string()

    @property
    def no_go_share(self) -> float:
        return float(self.no_go.mean())

    def resistance_at(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Resistance ``r`` of the given cells (1.0 on NO-GO)."""
        values = self.values[rows, cols].astype(np.float64) / self.max_cost
        return np.where(self.no_go[rows, cols], 1.0, values)

    def cell_centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Map coordinates ``(n, 2)`` of cell centres (fractional indices allowed)."""
        t = self.transform
        c = np.asarray(cols, dtype=np.float64) + 0.5
        r = np.asarray(rows, dtype=np.float64) + 0.5
        return np.column_stack((t.a * c + t.b * r + t.c, t.d * c + t.e * r + t.f))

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
                    labels = _label(~self.no_go, _EIGHT)
                    self._labels[corner_cutting] = labels
        return labels

    def metadata(self) -> dict:
        rows, cols = self.shape
        return {
            "name": self.name,
            "crs": self.crs_name,
            "bounds": list(self.bounds),
            "resolution": [self.res_x, self.res_y],
            "shape": [rows, cols],
            "width": cols,
            "height": rows,
            "dtype": str(self.values.dtype),
            "nodata": self.nodata,
            "max_cost": self.max_cost,
            "no_go_share": self.no_go_share,
            "source": self.source,
        }


def _label(mask: np.ndarray, structure: np.ndarray) -> np.ndarray:
    labels, _ = ndimage.label(mask, structure=structure)
    return labels.astype(np.int32, copy=False)


# -- loading ------------------------------------------------------------------------


def load_raster(path: Path, default_max_cost: int = DEFAULT_MAX_COST) -> CostRaster:
    """Read one GeoTIFF into a :class:`CostRaster`.

    Raises
    ------
    RasterLoadError
        If the file cannot be read, has no CRS or a geographic one, more than one
        band, a float dtype, negative values, a rotated grid, a bad name or tag.
    """
    path = Path(path)
    name = path.stem
    where = f"raster file {str(path)!r}"
    if not NAME_PATTERN.match(name):
        raise RasterLoadError(
            f"{where}: the file stem {name!r} is not a valid raster name; "
            "rename it to lower-case letters, digits, '_' or '-'"
        )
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
    return CostRaster(
        name=name, values=values, transform=transform, crs=crs, max_cost=max_cost,
        nodata=nodata, source=path.name,
    )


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
    ) -> Registry:
        """Load every ``*.tif`` and layer stack in ``folder``.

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
        paths = sorted(folder.glob("*.tif"))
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
                p.stem, load_raster(p, default_max_cost)))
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
