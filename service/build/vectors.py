"""Vector inputs: read anything OGR reads, reproject to the grid, burn into cell masks.

Areas (``--no-go``) and vegetation polygons are burnt by GDAL's rule (a cell is in when
its centre is); lines and points burn every cell they pass through. Roads (``--go``) are
buffered to their width in metres *and* their centre line is burnt, so a road narrower
than a cell still leaves an unbroken chain of cells.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyogrio
import shapely
from pyogrio.errors import DataLayerError, DataSourceError
from rasterio.crs import CRS
from rasterio.errors import CRSError
from rasterio.features import rasterize
from rasterio.warp import transform as transform_coords

from service.build.grid import Bounds, BuildError, Grid, intersects

VECTOR_HINT = "pass a vector file GDAL/OGR reads (GeoJSON, GeoPackage, Shapefile, ...)"

#: Full width in metres of a road by its ``highway`` class (``*_link`` as its parent).
DEFAULT_ROAD_WIDTHS_M: dict[str, float] = {
    "motorway": 14.0, "trunk": 11.0, "primary": 9.0, "secondary": 8.0, "tertiary": 7.0,
    "unclassified": 5.0, "residential": 6.0, "living_street": 5.0, "service": 4.0,
    "pedestrian": 6.0, "road": 5.0, "busway": 4.0, "construction": 5.0, "track": 3.0,
    "platform": 3.0, "cycleway": 2.5, "footway": 2.0, "bridleway": 2.0, "steps": 2.0,
    "corridor": 2.0, "elevator": 2.0, "path": 1.5, "trail": 1.5,
}  # fmt: skip
#: Width of a road class missing from the table.
DEFAULT_ROAD_WIDTH_M = 3.0

#: Forest density (0..1) of a vegetation polygon by its class.
DEFAULT_VEGETATION_DENSITY: dict[str, float] = {
    "forest": 0.8, "wood": 0.8, "scrub": 0.5, "orchard": 0.3, "vineyard": 0.3,
    "heath": 0.1, "grass": 0.0, "grassland": 0.0, "meadow": 0.0,
}  # fmt: skip
#: Attributes tried in turn for a vegetation polygon's class.
VEGETATION_ATTRIBUTES = ("natural", "landuse", "landcover")


@dataclass(frozen=True)
class VectorLayer:
    """The features of one vector file, in the grid's CRS, with a class each."""

    path: str
    flag: str
    geometries: np.ndarray  # shapely geometries, none empty
    classes: np.ndarray  # str, one per geometry
    dropped: int = 0  # features without a geometry, or polygons without area

    def note(self) -> str | None:
        if not self.dropped:
            return None
        return (
            f"{self.flag} {self.name}: left out {self.dropped} features without a usable "
            "geometry (empty, or a polygon of no area)"
        )

    @property
    def name(self) -> str:
        return os.path.basename(self.path)

    def bounds(self) -> Bounds:
        x0, y0, x1, y1 = (float(v) for v in shapely.total_bounds(self.geometries))
        return (x0, y0, x1, y1)


def read_vectors(
    path: str | os.PathLike[str],
    crs: CRS,
    attributes: tuple[str, ...],
    fallback: str,
    flag: str,
) -> VectorLayer:
    """Read every feature of the first layer of ``path`` and reproject it to ``crs``.

    A feature's class is the first of ``attributes`` it has a value for, else ``fallback``.

    Raises
    ------
    BuildError
        If the file is missing or unreadable, or has no CRS.
    """
    text = os.fspath(path)
    if "://" not in text and not text.startswith("/vsi") and not Path(text).exists():
        raise BuildError(f"{flag} file not found: {text}; {VECTOR_HINT}")
    try:
        info = pyogrio.read_info(text)
        columns = [a for a in attributes if a in list(info["fields"])]
        meta, _, wkb, fields = pyogrio.raw.read(text, columns=columns)
    except (DataSourceError, DataLayerError, OSError) as exc:
        raise BuildError(f"cannot read {flag} {text}: {exc}; {VECTOR_HINT}") from exc
    if meta["crs"] is None:
        raise BuildError(f"{flag} {text} has no CRS; assign one (e.g. ogr2ogr -a_srs EPSG:4326)")
    try:
        source_crs = CRS.from_user_input(meta["crs"])
    except CRSError as exc:
        raise BuildError(f"{flag} {text} has a CRS GDAL cannot use ({exc})") from exc
    # OSM extracts hold rings cut to two points: repaired where GEOS can, else dropped.
    geometries = shapely.from_wkb(wkb, on_invalid="fix") if len(wkb) else np.empty(0, dtype=object)
    classes = np.full(len(geometries), fallback, dtype=object)
    for values in reversed(fields):  # the first attribute wins: set it last
        values = np.asarray(values, dtype=object)
        present = np.array([v is not None and str(v).strip() != "" for v in values], dtype=bool)
        classes[present] = [str(v).strip() for v in values[present]]
    keep = ~(shapely.is_missing(geometries) | shapely.is_empty(geometries))
    keep[keep] = ~(
        (shapely.get_dimensions(geometries[keep]) == 2) & (shapely.area(geometries[keep]) == 0)
    )  # rings of two points: no area
    dropped = int((~keep).sum())
    geometries, classes = geometries[keep], classes[keep]
    if len(geometries) and source_crs != crs:
        geometries = shapely.transform(geometries, _reprojector(source_crs, crs))
    return VectorLayer(text, flag, geometries, classes.astype(str), dropped)


def _reprojector(src: CRS, dst: CRS):
    def reproject_xy(xy: np.ndarray) -> np.ndarray:
        x, y = transform_coords(src, dst, xy[:, 0], xy[:, 1])
        return np.column_stack((x, y))

    return reproject_xy


def check_on_grid(layer: VectorLayer, grid: Grid) -> None:
    """Refuse a layer none of whose features comes near the grid (wrong CRS or area)."""
    if not len(layer.geometries):
        return
    box = shapely.box(*grid.bounds)
    if (
        not intersects(layer.bounds(), grid.bounds)
        or not shapely.intersects(layer.geometries, box).any()
    ):
        minx, miny, maxx, maxy = layer.bounds()
        raise BuildError(
            f"{layer.flag} {layer.path}: none of its {len(layer.geometries)} features lies on "
            f"the grid {tuple(round(v) for v in grid.bounds)} in {grid.crs_name} (they span "
            f"{minx:.0f} {miny:.0f} {maxx:.0f} {maxy:.0f}); check the file's area and CRS "
            "or --bounds"
        )


def burn(geometries: np.ndarray, grid: Grid) -> np.ndarray:
    """Boolean mask of the cells the geometries cover (centre rule; lines 8-connected)."""
    if not len(geometries):
        return np.zeros(grid.shape, dtype=bool)
    burnt = rasterize(
        ((g, 1) for g in geometries),
        out_shape=grid.shape,
        transform=grid.transform,
        fill=0,
        dtype="uint8",
    )
    return burnt.astype(bool)


def road_width_m(road_class: str, widths: dict[str, float]) -> float:
    if road_class in widths:
        return widths[road_class]
    parent = road_class.removesuffix("_link")
    return widths.get(parent, widths.get("*", DEFAULT_ROAD_WIDTH_M))


def burn_roads(geometries: np.ndarray, width_m: float, grid: Grid) -> np.ndarray:
    """Cells of roads ``width_m`` wide: the buffered outline and the centre line itself."""
    lines = shapely.get_dimensions(geometries) < 2  # area:highway polygons keep their outline
    outlines = shapely.buffer(geometries[lines], width_m / 2, quad_segs=2)
    return burn(np.concatenate([geometries, outlines]), grid)


def density_raster(
    layers: list[VectorLayer], densities: dict[str, float], grid: Grid
) -> tuple[np.ndarray, list[str]]:
    """Forest density 0..1 from vegetation polygons (the densest class wins an overlap).

    Returns the float64 density (0 where no polygon) and notes on classes left out.
    """
    shapes: list = []
    missing: Counter[str] = Counter()
    for layer in layers:
        for geometry, name in zip(layer.geometries, layer.classes):
            if name in densities:
                shapes.append((densities[name], geometry))
            else:
                missing[f"{name} ({layer.name})"] += 1
    density = np.zeros(grid.shape, dtype=np.float64)
    if shapes:
        shapes.sort(key=lambda s: s[0])  # burnt in order: the last (densest) wins
        density = rasterize(
            ((g, d) for d, g in shapes),
            out_shape=grid.shape,
            transform=grid.transform,
            fill=0.0,
            dtype="float64",
        )
    notes = [
        f"vegetation class {name} has no density, left out of {count} features; "
        f"set one with --vegetation-density {name.split(' ')[0]}=VALUE"
        for name, count in sorted(missing.items())
    ]
    return density, notes
