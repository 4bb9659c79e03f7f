"""The target grid of a build: CRS (projected, metres), cells and extent.

With no grid asked for, a build keeps its first raster input's own grid (same transform
and shape, no resampling), as ``gdaldem`` and GRASS do. A grid asked for (``--resolution``,
``--bounds``, another ``--crs``) has square cells whose edges lie on the first raster
input's lattice (its origin plus whole cells) when that input is in the target CRS, else
on whole multiples of the cell size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from affine import Affine
from rasterio.crs import CRS
from rasterio.errors import CRSError
from rasterio.transform import array_bounds

if TYPE_CHECKING:
    from service.build.dem import RasterInput
    from service.build.vectors import VectorLayer

#: Largest grid a build will allocate (a typo in --bounds or --resolution must not eat RAM).
MAX_CELLS = 100_000_000

Bounds = tuple[float, float, float, float]

CRS_HINT = "pass a projected CRS in metres, e.g. --crs EPSG:3006"


class BuildError(ValueError):
    """A build input or output that cannot be used; ``code`` is stable, the message says why."""

    def __init__(self, message: str, code: str = "build_input") -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class Grid:
    """A north-up grid of cells in a projected CRS (square unless a raster input's own
    grid was kept)."""

    crs: CRS
    transform: Affine
    width: int
    height: int

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    @property
    def resolution_m(self) -> float:
        """The cell width (the cell size of a square grid)."""
        return float(self.transform.a)

    @property
    def res_x(self) -> float:
        return float(abs(self.transform.a))

    @property
    def res_y(self) -> float:
        return float(abs(self.transform.e))

    @property
    def square(self) -> bool:
        return bool(np.isclose(self.res_x, self.res_y, rtol=1e-9))

    @property
    def bounds(self) -> Bounds:
        x0, y0, x1, y1 = (float(v) for v in array_bounds(self.height, self.width, self.transform))
        return (x0, y0, x1, y1)

    @property
    def crs_name(self) -> str:
        epsg = self.crs.to_epsg()
        return f"EPSG:{epsg}" if epsg else self.crs.to_string()


def projected_crs(crs: str | CRS, what: str = "target CRS") -> CRS:
    """``crs`` as a :class:`CRS`, refused unless projected and in metres."""
    try:
        target = CRS.from_user_input(crs)
    except CRSError as exc:
        raise BuildError(f"unknown {what} {str(crs)!r}: {exc}; {CRS_HINT}") from exc
    if not target.is_projected:
        raise BuildError(
            f"{what} {str(crs)!r} is geographic (slope on degrees is wrong); {CRS_HINT}"
        )
    unit, factor = target.linear_units_factor
    if factor != 1.0:
        raise BuildError(f"{what} {str(crs)!r} is in {unit}, not metres; {CRS_HINT}")
    return target


def check_resolution(resolution_m: float) -> float:
    if not (
        isinstance(resolution_m, int | float) and resolution_m > 0 and math.isfinite(resolution_m)
    ):
        raise BuildError(f"resolution must be positive metres, got {resolution_m!r}")
    return float(resolution_m)


#: How close (in cells) a bound may be to a lattice line to count as on it (rounding).
ON_LINE = 1e-6


def snapped_grid(
    crs: CRS, bounds: Bounds, resolution_m: float, anchor: tuple[float, float] = (0.0, 0.0)
) -> Grid:
    """The grid covering ``bounds`` whose edges lie on the lattice ``anchor + k *
    resolution_m`` (default: whole multiples of ``resolution_m``)."""
    resolution_m = check_resolution(resolution_m)
    minx, miny, maxx, maxy = bounds
    if not (all(map(math.isfinite, bounds)) and minx < maxx and miny < maxy):
        raise BuildError(f"bounds {bounds} are not a box; expected finite minx < maxx, miny < maxy")
    ax, ay = anchor
    left = math.floor((minx - ax) / resolution_m + ON_LINE)
    bottom = math.floor((miny - ay) / resolution_m + ON_LINE)
    right = math.ceil((maxx - ax) / resolution_m - ON_LINE)
    top = math.ceil((maxy - ay) / resolution_m - ON_LINE)
    width, height = right - left, top - bottom
    if width * height > MAX_CELLS:
        raise BuildError(
            f"grid of {height} x {width} cells at {resolution_m:g} m over {bounds} "
            f"exceeds {MAX_CELLS} cells; pass smaller --bounds or a coarser "
            "--resolution (bounds are in the target CRS's metres)"
        )
    # Built directly: rasterio's from_origin uses Affine "*", which affine 3 warns about.
    transform = Affine(
        resolution_m, 0.0, ax + left * resolution_m, 0.0, -resolution_m, ay + top * resolution_m
    )
    return Grid(crs, transform, width, height)


def own_grid(raster: RasterInput) -> Grid | None:
    """The raster input's own grid, if it is north-up in a projected CRS in metres."""
    t = raster.transform
    if t.b != 0 or t.d != 0 or t.a <= 0 or t.e >= 0:
        return None
    if not (raster.crs.is_projected and raster.crs.linear_units_factor[1] == 1.0):
        return None
    height, width = raster.shape
    return Grid(raster.crs, t, width, height)


def lattice_anchor(crs: CRS, rasters: list[RasterInput]) -> tuple[float, float]:
    """The origin of the first raster input's grid if it is in ``crs`` (north-up), else 0."""
    if rasters and rasters[0].crs == crs and own_grid(rasters[0]) is not None:
        t = rasters[0].transform
        return (float(t.c), float(t.f))
    return (0.0, 0.0)


def overlap(boxes: list[tuple[str, Bounds]]) -> Bounds:
    """The intersection of named boxes; a :class:`BuildError` naming them if it is empty."""
    minx = max(b[0] for _, b in boxes)
    miny = max(b[1] for _, b in boxes)
    maxx = min(b[2] for _, b in boxes)
    maxy = min(b[3] for _, b in boxes)
    if not (minx < maxx and miny < maxy):
        names = ", ".join(name for name, _ in boxes)
        raise BuildError(
            f"the inputs {names} do not overlap; pass rasters of the same area or --bounds"
        )
    return (minx, miny, maxx, maxy)


def union(boxes: list[Bounds]) -> Bounds:
    return (
        min(b[0] for b in boxes),
        min(b[1] for b in boxes),
        max(b[2] for b in boxes),
        max(b[3] for b in boxes),
    )


def intersects(a: Bounds, b: Bounds) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def target_crs(crs: str | CRS | None, rasters: list[RasterInput]) -> CRS:
    """``crs`` if given, else the first raster input's if projected in metres, else an error."""
    if crs is not None:
        return projected_crs(crs)
    for raster in rasters:
        if raster.crs.is_projected and raster.crs.linear_units_factor[1] == 1.0:
            return raster.crs
    if rasters:
        first = rasters[0]
        raise BuildError(
            f"{first.what} {first.source} is in {first.crs.to_string()}, not a projected CRS "
            f"in metres (slope on degrees is wrong); {CRS_HINT}"
        )
    raise BuildError(
        f"vector inputs alone give no projected grid; {CRS_HINT} (EPSG:3067 for Finland)"
    )


def target_grid(
    crs: CRS,
    resolution_m: float | None,
    bounds: Bounds | None,
    rasters: list[RasterInput],
    layers: list[VectorLayer],
) -> Grid:
    """The grid of a build: the first raster input's own with no options (and only inputs
    that cover it); else cell size and extent from the options or the inputs, on the
    first raster input's lattice (see the module's docstring)."""
    if resolution_m is None and bounds is None and rasters and rasters[0].crs == crs:
        own = own_grid(rasters[0])
        if own is not None and all(_covers(r.bounds_in(crs), own.bounds) for r in rasters[1:]):
            return own
    if resolution_m is None:
        same = [r for r in rasters if r.crs == crs]
        if not same:
            raise BuildError(
                f"no raster input is in {crs.to_string()} to take the cell size "
                "from; pass --resolution METRES"
            )
        res_x, res_y = same[0].resolution
        if not np.isclose(res_x, res_y, rtol=1e-9):
            raise BuildError(
                f"{same[0].what} {same[0].source} has {res_x:g} x {res_y:g} cells; "
                "pass --resolution METRES for square ones"
            )
        resolution_m = float(res_x)
    if bounds is None:
        if rasters:
            bounds = overlap([(r.source, r.bounds_in(crs)) for r in rasters])
        else:
            boxes = [layer.bounds() for layer in layers if len(layer.geometries)]
            if not boxes:
                raise BuildError(
                    "the vector inputs hold no features to take the extent from; pass --bounds"
                )
            bounds = union(boxes)
    x0, y0, x1, y1 = bounds
    return snapped_grid(crs, (x0, y0, x1, y1), resolution_m, lattice_anchor(crs, rasters))


def _covers(outer: Bounds, inner: Bounds) -> bool:
    return (
        outer[0] <= inner[0]
        and outer[1] <= inner[1]
        and outer[2] >= inner[2]
        and (outer[3] >= inner[3])
    )
