"""Inputs for the builder's tests: small DEMs, GeoJSON and GeoPackage files made on the fly."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyogrio
import rasterio
import shapely
from affine import Affine
from rasterio.warp import transform as warp_transform

RES = 10.0
WEST, NORTH = 320_000.0, 6_400_000.0  # whole multiples of RES: grids are kept as they are
ROWS, COLS = 20, 30


def write_plane_dem(
    path: Path,
    gradient_x: float = 0.0,
    gradient_y: float = 0.0,
    rows: int = ROWS,
    cols: int = COLS,
    base: float = 100.0,
    crs: str = "EPSG:3006",
) -> Path:
    """A plane z = base + gx*x + gy*y (metres) on a 10 m grid at (WEST, NORTH) in ``crs``."""
    x = np.arange(cols)[None, :] * RES
    y = -np.arange(rows)[:, None] * RES
    z = (base + gradient_x * x + gradient_y * y).astype(np.float32)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=cols,
        height=rows,
        count=1,
        dtype="float32",
        crs=crs,
        nodata=-9999.0,
        transform=Affine(RES, 0, WEST, 0, -RES, NORTH),
    ) as dst:
        dst.write(z, 1)
    return path


def box(col0: float, row0: float, col1: float, row1: float) -> shapely.Polygon:
    """A rectangle given in cell units from the grid's top-left corner."""
    return shapely.box(WEST + col0 * RES, NORTH - row1 * RES, WEST + col1 * RES, NORTH - row0 * RES)


def row_line(row: int, col0: float = -5, col1: float = COLS + 5) -> shapely.LineString:
    """A horizontal line through the centres of ``row`` (by default past both grid edges)."""
    y = NORTH - (row + 0.5) * RES
    return shapely.LineString([(WEST + col0 * RES, y), (WEST + col1 * RES, y)])


def write_geojson(
    path: Path, geometries: list, properties: list[dict] | None = None, crs: str = "EPSG:3006"
) -> Path:
    """GeoJSON with a ``crs`` member (GDAL honours it); lon/lat when ``crs`` is EPSG:4326."""
    properties = properties or [{} for _ in geometries]
    features = [
        {"type": "Feature", "properties": p, "geometry": shapely.geometry.mapping(g)}
        for g, p in zip(geometries, properties)
    ]
    body = {"type": "FeatureCollection", "features": features}
    if crs != "EPSG:4326":
        code = crs.split(":")[1]
        body["crs"] = {"type": "name", "properties": {"name": f"urn:ogc:def:crs:EPSG::{code}"}}
    path.write_text(json.dumps(body))
    return path


def to_lonlat(geometry, crs: str = "EPSG:3006"):
    def reproject(xy):
        lon, lat = warp_transform(crs, "EPSG:4326", xy[:, 0], xy[:, 1])
        return np.column_stack((lon, lat))

    return shapely.transform(geometry, reproject)


def write_gpkg(path: Path, geometries: list, crs: str = "EPSG:3006", **fields) -> Path:
    """A GeoPackage (a second OGR format) with string ``fields``."""
    names = list(fields)
    data = [np.array(fields[n], dtype=object) for n in names]
    pyogrio.raw.write(
        path,
        shapely.to_wkb(np.array(geometries, dtype=object)),
        data,
        names,
        crs=crs,
        driver="GPKG",
        geometry_type="Unknown",
    )
    return path
