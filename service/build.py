"""Build a cost raster from a DEM: slope by Horn's method, sea and nodata as NO-GO.

The minimal recipe behind the embedded default raster (``rasters/goteborg.tif``)::

    DEM --reproject_dem--> heights (projected, metres) --horn_slope_deg--> slope
    cost = round(clip(slope_deg, 0, max_cost - 1)); height <= sea level or nodata -> max_cost

Later layers (forest, vectors, unit-class profiles) add to ``cost`` before it is written.
``costrasterkit build`` reaches this module through :func:`add_build_arguments` and
:func:`run_build`. No FastAPI or pydantic here.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.errors import CRSError, RasterioIOError
from rasterio.transform import array_bounds
from rasterio.warp import Resampling, reproject, transform_bounds

__all__ = [
    "DEFAULT_DEM",
    "MAX_CELLS",
    "BuildError",
    "BuildReport",
    "add_build_arguments",
    "build_cost_raster",
    "default_dem_path",
    "horn_slope_deg",
    "reproject_dem",
    "run_build",
]

#: Largest grid a build will allocate (a typo in --bounds or --resolution must not eat RAM).
MAX_CELLS = 100_000_000

Bounds = tuple[float, float, float, float]

_DEM_HINT = "pass --dem with a GDAL raster (GeoTIFF, .hgt, zip://a.zip!b.hgt, a .zip of one .hgt)"
_CRS_HINT = "pass a projected CRS in metres, e.g. --crs EPSG:3006"
_GTIFF_OPTIONS = {"tiled": True, "blockxsize": 256, "blockysize": 256, "compress": "deflate"}


class BuildError(ValueError):
    """A build input or output that cannot be used; ``code`` is stable, the message says why."""

    def __init__(self, message: str, code: str = "build_input") -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class BuildReport:
    """What :func:`build_cost_raster` wrote."""

    out_path: str
    shape: tuple[int, int]
    crs: str
    resolution_m: float
    bounds: Bounds
    share_no_go: float
    max_cost: int


def default_dem_path() -> str:
    """GDAL path of the DEM shipped in ``rasters/source/`` (the default of ``--dem``)."""
    archive = Path(__file__).resolve().parents[1] / "rasters" / "source" / "N57E011.hgt.zip"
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


def _gdal_source(dem_path: str | os.PathLike[str]) -> str:
    """The GDAL path to open; a plain ``.zip`` holding one ``.hgt`` becomes ``zip://...!x.hgt``."""
    text = os.fspath(dem_path)
    if "://" in text or text.startswith("/vsi"):
        return text  # zip://, remote or virtual: GDAL's own error names the path
    path = Path(text)
    if not path.is_file():
        raise BuildError(f"DEM file not found: {path}; {_DEM_HINT}")
    if path.suffix.lower() != ".zip":
        return text
    try:
        with zipfile.ZipFile(path) as archive:
            members = [name for name in archive.namelist() if name.lower().endswith(".hgt")]
    except (OSError, zipfile.BadZipFile) as exc:
        raise BuildError(f"cannot read DEM archive {path}: {exc}; {_DEM_HINT}") from exc
    if len(members) != 1:
        raise BuildError(
            f"DEM archive {path} holds {len(members)} .hgt files {members}; "
            f"name one as zip://{path.resolve()}!MEMBER.hgt"
        )
    return f"zip://{path.resolve()}!{members[0]}"


def _projected_crs(crs: str | CRS) -> CRS:
    try:
        target = CRS.from_user_input(crs)
    except CRSError as exc:
        raise BuildError(f"unknown target CRS {crs!r}: {exc}; {_CRS_HINT}") from exc
    if not target.is_projected:
        raise BuildError(
            f"target CRS {crs!r} is geographic (slope on degrees is wrong); {_CRS_HINT}"
        )
    unit, factor = target.linear_units_factor
    if factor != 1.0:
        raise BuildError(f"target CRS {crs!r} is in {unit}, not metres; {_CRS_HINT}")
    return target


def _snapped_grid(bounds: Bounds, resolution_m: float) -> tuple[Affine, int, int]:
    """Transform, width, height of the grid covering ``bounds`` on whole multiples of res."""
    minx, miny, maxx, maxy = bounds
    if not (all(map(math.isfinite, bounds)) and minx < maxx and miny < maxy):
        raise BuildError(f"bounds {bounds} are not a box; expected finite minx < maxx, miny < maxy")
    left, bottom = math.floor(minx / resolution_m), math.floor(miny / resolution_m)
    right, top = math.ceil(maxx / resolution_m), math.ceil(maxy / resolution_m)
    width, height = right - left, top - bottom
    if width * height > MAX_CELLS:
        raise BuildError(
            f"grid of {height} x {width} cells at {resolution_m:g} m over {bounds} "
            f"exceeds {MAX_CELLS} cells; pass smaller --bounds or a coarser "
            "--resolution (bounds are in the target CRS's metres)"
        )
    # Built directly: rasterio's from_origin uses Affine "*", which affine 3 warns about.
    transform = Affine(
        resolution_m, 0.0, left * resolution_m, 0.0, -resolution_m, top * resolution_m
    )
    return transform, width, height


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
    if not (resolution_m > 0 and math.isfinite(resolution_m)):
        raise BuildError(f"resolution must be positive metres, got {resolution_m!r}")
    target = _projected_crs(crs)
    source = _gdal_source(src_path)
    try:
        with rasterio.open(source) as src:
            if src.crs is None:
                raise BuildError(f"DEM {source} has no CRS; georeference it first")
            extent = (
                bounds if bounds is not None else transform_bounds(src.crs, target, *src.bounds)
            )
            transform, width, height = _snapped_grid(tuple(extent), resolution_m)
            heights = np.full((height, width), np.nan, dtype=np.float64)
            reproject(
                rasterio.band(src, 1),
                heights,
                src_nodata=src.nodata,
                dst_transform=transform,
                dst_crs=target,
                dst_nodata=np.nan,
                resampling=Resampling.bilinear,
            )
    except RasterioIOError as exc:
        raise BuildError(f"cannot read DEM {source}: {exc}; {_DEM_HINT}") from exc
    if np.isnan(heights).all():
        raise BuildError(
            f"the grid {tuple(extent)} in {target} does not overlap DEM {source}; "
            "check --bounds (target CRS metres) and --crs"
        )
    return heights, transform, target


def build_cost_raster(
    out_path: str | os.PathLike[str],
    *,
    dem_path: str | os.PathLike[str],
    crs: str | CRS = "EPSG:3006",
    resolution_m: float = 50.0,
    sea_level_m: float = 0.0,
    max_cost: int = 90,
    bounds: Bounds | None = None,
) -> BuildReport:
    """Write a uint8 cost GeoTIFF: rounded slope degrees, ``max_cost`` = NO-GO.

    Cells at or below ``sea_level_m``, nodata, outside the DEM, or whose Horn window
    touches nodata get ``max_cost``. The file is written beside ``out_path`` and moved
    into place, so a failed build leaves neither output nor temporary file.

    Raises
    ------
    BuildError
        If an input is unusable (see :func:`reproject_dem`), ``max_cost`` is not in
        1..255, or the output cannot be written (code ``"build_output"``).
    """
    if isinstance(max_cost, bool) or not isinstance(max_cost, int) or not 1 <= max_cost <= 255:
        raise BuildError(
            f"max_cost must be an integer in 1..255 (stored as bytes), got {max_cost!r}"
        )
    source = _gdal_source(dem_path)
    heights, transform, target = reproject_dem(source, crs, resolution_m, bounds)
    slope = horn_slope_deg(heights, resolution_m, resolution_m)
    no_go = ~(heights > sea_level_m) | np.isnan(slope)
    if no_go.all():
        raise BuildError(
            f"every cell would be NO-GO (height <= {sea_level_m} m or nodata); "
            "check --sea-level and --bounds"
        )
    cost = np.rint(np.clip(np.nan_to_num(slope), 0, max_cost - 1)).astype(np.uint8)
    cost[no_go] = max_cost
    tags = {
        "COSTRASTERKIT_MAX_COST": str(max_cost),
        "COSTRASTERKIT_RECIPE": f"slope_deg(horn) clip 0..{max_cost - 1} rounded; "
        f"height<={sea_level_m:g} m or nodata -> {max_cost}",
        "COSTRASTERKIT_SOURCES": os.path.basename(source),
    }
    _write_atomically(Path(out_path), cost, transform, target, tags)
    return BuildReport(
        out_path=os.fspath(out_path),
        shape=cost.shape,
        crs=target.to_string(),
        resolution_m=float(resolution_m),
        bounds=array_bounds(*cost.shape, transform),
        share_no_go=float(no_go.mean()),
        max_cost=max_cost,
    )


def _write_atomically(
    out: Path, cost: np.ndarray, transform: Affine, crs: CRS, tags: dict[str, str]
) -> None:
    # A fresh name (not mkstemp, whose 0600 mode would stick): GDAL creates it with the umask.
    tmp = out.with_name(f".{out.name}.{uuid.uuid4().hex[:12]}.tmp")
    try:
        height, width = cost.shape
        with rasterio.open(
            tmp,
            "w",
            driver="GTiff",
            width=width,
            height=height,
            count=1,
            dtype="uint8",
            crs=crs,
            transform=transform,
            **_GTIFF_OPTIONS,
        ) as dst:
            dst.write(cost, 1)
            dst.update_tags(**tags)
        os.replace(tmp, out)
    except OSError as exc:  # RasterioIOError is an OSError too
        raise BuildError(
            f"cannot write {out}: {exc}; --out must name a file in an existing, writable folder",
            code="build_output",
        ) from exc
    finally:
        tmp.unlink(missing_ok=True)


def add_build_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``costrasterkit build`` to ``parser``."""
    parser.add_argument("--dem", default=DEFAULT_DEM, help="DEM (default: rasters/source/)")
    parser.add_argument("--out", required=True, help="output GeoTIFF path")
    parser.add_argument("--crs", default="EPSG:3006", help="projected target CRS in metres")
    parser.add_argument("--resolution", type=float, default=50.0, help="cell size in metres")
    parser.add_argument("--sea-level", type=float, default=0.0, help="NO-GO at or below, m")
    parser.add_argument(
        "--bounds",
        type=float,
        nargs=4,
        metavar=("MINX", "MINY", "MAXX", "MAXY"),
        help="extent in the target CRS (default: the whole DEM)",
    )
    parser.add_argument("--max-cost", type=int, default=90, help="NO-GO value, 1..255")


def run_build(args: argparse.Namespace) -> int:
    """Run ``costrasterkit build``: print a one-line summary, return 0 (2 on a BuildError)."""
    try:
        report = build_cost_raster(
            args.out,
            dem_path=args.dem,
            crs=args.crs,
            resolution_m=args.resolution,
            sea_level_m=args.sea_level,
            max_cost=args.max_cost,
            bounds=tuple(args.bounds) if args.bounds else None,
        )
    except BuildError as exc:
        print(f"costrasterkit build: error: {exc}", file=sys.stderr)
        return 2
    rows, cols = report.shape
    minx, miny, maxx, maxy = report.bounds
    print(
        f"wrote {report.out_path}: {rows} x {cols} cells of {report.resolution_m:g} m, "
        f"{report.crs}, bounds {minx:.0f} {miny:.0f} {maxx:.0f} {maxy:.0f}, "
        f"NO-GO {report.share_no_go:.1%} (value {report.max_cost})"
    )
    return 0
