"""Raster inputs: GDAL paths, reading a DEM or forest raster onto the grid, Horn's slope."""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.errors import RasterioIOError
from rasterio.warp import Resampling, reproject, transform_bounds

from service.build.grid import Bounds, BuildError, Grid, projected_crs, snapped_grid

DEM_HINT = "pass --dem with a GDAL raster (GeoTIFF, .hgt, zip://a.zip!b.hgt, a .zip of one .hgt)"
FOREST_HINT = "pass --forest with a single-band GDAL raster of forest density"


def default_dem_path() -> str:
    """GDAL path of the DEM shipped in ``rasters/source/`` (used by the README's command)."""
    archive = Path(__file__).resolve().parents[2] / "rasters" / "source" / "N57E011.hgt.zip"
    return f"zip://{archive}!N57E011.hgt"


DEFAULT_DEM = default_dem_path()


def horn_slope_deg(elevation: np.ndarray, res_x: float, res_y: float) -> np.ndarray:
    """Slope in degrees by Horn's (1981) 3x3 finite differences.

    Parameters
    ----------
    elevation : numpy.ndarray
        2-D heights in metres on a projected grid, NaN where unknown.
    res_x, res_y : float
        Cell width and height in metres (positive; non-square allowed).

    Returns
    -------
    numpy.ndarray
        float64 slope in degrees, same shape. A cell is NaN when it or any of its
        8 neighbours is NaN. Borders are replicated (``np.pad(mode="edge")``), so on an
        edge the gradient across that edge is half the true one (exact on a plane
        only in the interior and for the component along the edge).

    Raises
    ------
    ValueError
        If ``elevation`` is not a non-empty 2-D array or a resolution is not positive.
    """
    z = np.asarray(elevation, dtype=np.float64)
    if z.ndim != 2 or z.size == 0:
        raise ValueError(f"elevation must be a non-empty 2-D array, got shape {z.shape}")
    if not (res_x > 0 and res_y > 0 and math.isfinite(res_x) and math.isfinite(res_y)):
        raise ValueError(f"resolutions must be positive metres, got {res_x!r}, {res_y!r}")
    p = np.pad(z, 1, mode="edge")
    top, mid, bot = p[:-2], p[1:-1], p[2:]
    dz_dx = (
        (top[:, 2:] + 2 * mid[:, 2:] + bot[:, 2:]) - (top[:, :-2] + 2 * mid[:, :-2] + bot[:, :-2])
    ) / (8 * res_x)
    dz_dy = (
        (bot[:, :-2] + 2 * bot[:, 1:-1] + bot[:, 2:])
        - (top[:, :-2] + 2 * top[:, 1:-1] + top[:, 2:])
    ) / (8 * res_y)
    slope = np.degrees(np.arctan(np.hypot(dz_dx, dz_dy)))
    slope[np.isnan(z)] = np.nan  # Horn ignores the centre cell; an unknown centre stays unknown
    return slope


def gdal_source(path: str | os.PathLike[str], what: str = "DEM", hint: str = DEM_HINT) -> str:
    """The GDAL path to open; a plain ``.zip`` holding one ``.hgt`` becomes ``zip://...!x.hgt``."""
    text = os.fspath(path)
    if "://" in text or text.startswith("/vsi"):
        return text  # zip://, remote or virtual: GDAL's own error names the path
    file = Path(text)
    if not file.is_file():
        raise BuildError(f"{what} file not found: {file}; {hint}")
    if file.suffix.lower() != ".zip":
        return text
    try:
        with zipfile.ZipFile(file) as archive:
            members = [name for name in archive.namelist() if name.lower().endswith(".hgt")]
    except (OSError, zipfile.BadZipFile) as exc:
        raise BuildError(f"cannot read {what} archive {file}: {exc}; {hint}") from exc
    if len(members) != 1:
        raise BuildError(
            f"{what} archive {file} holds {len(members)} .hgt files {members}; "
            f"name one as zip://{file.resolve()}!MEMBER.hgt"
        )
    return f"zip://{file.resolve()}!{members[0]}"


@dataclass(frozen=True)
class RasterInput:
    """A raster input as opened: where it is, its CRS, extent and pixel size."""

    what: str
    source: str
    hint: str
    crs: CRS
    bounds: Bounds
    resolution: tuple[float, float]
    transform: Affine = Affine.identity()
    shape: tuple[int, int] = (0, 0)

    def bounds_in(self, crs: CRS) -> Bounds:
        return tuple(transform_bounds(self.crs, crs, *self.bounds))


def open_raster_input(
    path: str | os.PathLike[str], what: str = "DEM", hint: str = DEM_HINT
) -> RasterInput:
    """Open a raster input far enough to know its CRS and extent (a clear error otherwise)."""
    source = gdal_source(path, what, hint)
    try:
        with rasterio.open(source) as src:
            if src.crs is None:
                raise BuildError(f"{what} {source} has no CRS; georeference it first")
            return RasterInput(
                what,
                source,
                hint,
                src.crs,
                tuple(src.bounds),
                src.res,
                src.transform,
                (src.height, src.width),
            )
    except RasterioIOError as exc:
        raise BuildError(f"cannot read {what} {source}: {exc}; {hint}") from exc


def read_onto_grid(
    raster: RasterInput, grid: Grid, resampling: Resampling = Resampling.bilinear
) -> np.ndarray:
    """Band 1 of ``raster`` resampled onto ``grid``: float64, NaN for nodata and outside.

    Raises
    ------
    BuildError
        If the file cannot be read or does not overlap the grid.
    """
    values = np.full(grid.shape, np.nan, dtype=np.float64)
    try:
        with rasterio.open(raster.source) as src:
            if src.crs == grid.crs and src.transform == grid.transform and src.shape == grid.shape:
                band = src.read(1, masked=True)  # its own grid: read as it is, no resampling
                return np.ma.filled(band.astype(np.float64), np.nan)
            reproject(
                rasterio.band(src, 1),
                values,
                src_nodata=src.nodata,
                dst_transform=grid.transform,
                dst_crs=grid.crs,
                dst_nodata=np.nan,
                resampling=resampling,
            )
    except RasterioIOError as exc:
        raise BuildError(
            f"cannot read {raster.what} {raster.source}: {exc}; {raster.hint}"
        ) from exc
    if np.isnan(values).all():
        raise BuildError(
            f"the grid {grid.bounds} in {grid.crs_name} does not overlap {raster.what} "
            f"{raster.source}; check --bounds (target CRS metres) and --crs"
        )
    return values


def reproject_dem(
    src_path: str | os.PathLike[str],
    crs: str | CRS,
    resolution_m: float,
    bounds: Bounds | None = None,
) -> tuple[np.ndarray, Affine, CRS]:
    """Read a DEM and resample it bilinearly onto a square grid in a projected CRS.

    Parameters
    ----------
    src_path : str or os.PathLike
        Any GDAL raster: a file, ``zip://archive.zip!member.hgt``, or a plain ``.zip``
        holding exactly one ``.hgt``.
    crs : str or rasterio.crs.CRS
        Projected target CRS in metres, e.g. ``"EPSG:3006"``.
    resolution_m : float
        Cell size in metres.
    bounds : (minx, miny, maxx, maxy), optional
        Extent in the target CRS; default the source's bounds transformed to it.
        Snapped outward to whole multiples of ``resolution_m``.

    Returns
    -------
    (numpy.ndarray, affine.Affine, rasterio.crs.CRS)
        float64 heights with NaN for nodata and outside the source, the grid's
        transform, and the target CRS.

    Raises
    ------
    BuildError
        If the file is missing or unreadable, the CRS is geographic or not in metres,
        the resolution is not positive, the grid is empty or too large, or the grid
        does not overlap the DEM.
    """
    target = projected_crs(crs)
    dem = open_raster_input(src_path)
    grid = snapped_grid(
        target, bounds if bounds is not None else dem.bounds_in(target), resolution_m
    )
    return read_onto_grid(dem, grid), grid.transform, target
