"""Cost rasters from GeoTIFF files: checks, loading, elevation sidecars.

A file ``<name>.tif`` holds one band of integers ``0..max_cost`` (tag
``COSTRASTERKIT_MAX_COST``, else the default); a raster of ``lazy_min_cells`` cells or
more is opened to be read window by window (:mod:`.lazy`) instead of loaded. Its
elevation, if any, lies beside it in ``<name>.elevation.tif`` (same grid).
"""

from __future__ import annotations

from pathlib import Path, PurePosixPath

import numpy as np
import rasterio

from service.errors import NoElevation, RasterLoadError
from service.raster.lazy import LAZY_DTYPES, LazyCostRaster
from service.raster.memory import DEFAULT_MAX_COST, NAME_PATTERN, CostRaster

MAX_COST_TAG = "COSTRASTERKIT_MAX_COST"

#: Either kind of raster: both answer the same queries (see :class:`LazyCostRaster`).
AnyRaster = CostRaster | LazyCostRaster


def load_raster(path: Path, default_max_cost: int = DEFAULT_MAX_COST, routing=None) -> CostRaster:
    """Read one GeoTIFF into a :class:`CostRaster`.

    Raises
    ------
    RasterLoadError
        If the file cannot be read, has no CRS or a geographic one, more than one
        band, a float dtype, negative values, a rotated grid, a bad name or tag.
    """
    path, name, where = checked_name(path)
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
    extra = {} if routing is None else {"routing": routing}
    raster = CostRaster(
        name=name,
        values=values,
        transform=transform,
        crs=crs,
        max_cost=max_cost,
        nodata=nodata,
        source=path.name,
        **extra,
    )
    raster.components(False)  # at load time, so the first query does not pay for it
    return raster


def open_raster(
    path: Path | PurePosixPath,
    default_max_cost: int = DEFAULT_MAX_COST,
    lazy_min_cells: int | None = None,
    routing=None,
    window_max_cells: int | None = None,
) -> AnyRaster:
    """Load a GeoTIFF, or open it to be read window by window if it has at least
    ``lazy_min_cells`` cells (:class:`~service.raster.lazy.LazyCostRaster`);
    ``routing`` is the :class:`~service.engine.router.RouterConfig` of a loaded one.

    Raises
    ------
    RasterLoadError
        As :func:`load_raster`; and for a large raster that is not uint8 or uint16.
    """
    path, name, where = checked_name(path)
    try:
        with rasterio.open(path) as src:
            big = lazy_min_cells is not None and src.width * src.height >= lazy_min_cells
            if not big:
                return load_raster(path, default_max_cost, routing)
            problem = _shape_problem(src)
            if not problem and src.dtypes[0] not in LAZY_DTYPES:
                problem = (
                    f"has dtype {src.dtypes[0]} and {src.width * src.height} cells; "
                    "a raster read window by window must be uint8 or uint16"
                )
            if problem:
                raise RasterLoadError(f"{where}: {problem}")
            max_cost = _max_cost(src.tags(), default_max_cost, where)
    except rasterio.RasterioIOError as exc:
        raise RasterLoadError(f"{where}: cannot be read as a raster ({exc})") from None
    if window_max_cells is None:
        return LazyCostRaster(path, name, max_cost)
    return LazyCostRaster(path, name, max_cost, window_max_cells)


def checked_name(path: Path | PurePosixPath) -> tuple[Path, str, str]:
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
                "by window; elevation is only kept beside rasters held in memory"
            )
        raster.elevation = _read_elevation(sidecar, raster, strict=True)
    elif stacked.exists() and raster.storage == "memory":
        raster.elevation = _read_elevation(stacked, raster, strict=False)
    return raster


def _read_elevation(path: Path, raster, strict: bool) -> np.ndarray | None:
    where = f"elevation sidecar {str(path)!r}"
    try:
        with rasterio.open(path) as src:
            same = (
                src.shape == raster.shape
                and src.transform.almost_equals(raster.transform)
                and src.crs == raster.crs
            )
            if not same:
                if not strict:
                    return None
                raise RasterLoadError(
                    f"{where} lies on another grid than raster {raster.name!r}: shape "
                    f"{list(src.shape)} vs {list(raster.shape)}, origin "
                    f"[{src.transform.c}, {src.transform.f}] vs [{raster.transform.c}, "
                    f"{raster.transform.f}], resolution {list(src.res)} vs "
                    f"{[raster.res_x, raster.res_y]}, CRS {src.crs} vs {raster.crs}; "
                    "resample it onto the cost raster's grid"
                )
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
            "grid) beside its GeoTIFF"
        )
    return raster.elevation


def orphan_sidecar(path: Path, rasters: dict) -> None:
    name = path.name.removesuffix(ELEVATION_SUFFIX)
    if name not in rasters:
        raise RasterLoadError(
            f"elevation sidecar {str(path)!r} has no cost raster {name}.tif beside it"
        )
