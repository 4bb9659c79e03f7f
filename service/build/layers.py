"""The layers of one area on one grid, and their on-disk form, the layer stack.

A layer stack is a folder ``<area>.layers/`` holding ``manifest.json`` and up to three
single-band GeoTIFFs on the same grid (see ``rasters/README.md``):

* ``elevation.tif`` — float32 metres, NaN where unknown (slope is derived from it; a
  direct build keeps float64, so a rare cell may round the other way);
* ``forest.tif`` — uint8 forest density in whole percent, 0..100;
* ``features.tif`` — uint32 bit mask: bit ``k`` set where feature class ``k`` lies.

The manifest names the feature classes (``kind`` ``area`` for NO-GO inputs, ``road`` for
GO inputs, their bit and source), the sea level and the sources. Profiles turn a stack
into cost rasters (:mod:`service.build.compose`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rasterio
from rasterio.errors import RasterioIOError

from service import __version__
from service.build.dem import horn_slope_deg
from service.build.grid import BuildError, Grid
from service.build.output import write_folder_atomically, write_geotiff

STACK_SUFFIX = ".layers"
MANIFEST = "manifest.json"
FORMAT = "costrasterkit-layers"
FORMAT_VERSION = 1
#: Layer name -> (file, dtype, nodata, GeoTIFF predictor).
LAYER_FILES = {
    "elevation": ("elevation.tif", "float32", float("nan"), 3),
    "forest": ("forest.tif", "uint8", None, 2),
    "features": ("features.tif", "uint32", None, None),
}
MAX_CLASSES = 32
KINDS = ("area", "road")


@dataclass(frozen=True)
class FeatureClass:
    """One class of vector features: ``kind`` ``area`` (``--no-go``) or ``road`` (``--go``)."""

    kind: str
    name: str
    bit: int
    source: str
    width_m: float | None = None


@dataclass(eq=False)
class Layers:
    """Everything a profile needs to make a cost raster; any layer may be missing."""

    grid: Grid
    elevation: np.ndarray | None = None
    forest_pct: np.ndarray | None = None
    features: np.ndarray | None = None
    classes: tuple[FeatureClass, ...] = ()
    sea_level_m: float | None = None
    sources: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    _slope: np.ndarray | None = field(default=None, init=False, repr=False)

    def mask(self, feature_class: FeatureClass) -> np.ndarray:
        """Cells where ``feature_class`` lies."""
        assert self.features is not None
        return (self.features & np.uint32(1 << feature_class.bit)) != 0

    def of_kind(self, kind: str) -> list[FeatureClass]:
        return [c for c in self.classes if c.kind == kind]

    def slope_deg(self) -> np.ndarray | None:
        """Horn slope of the elevation layer (computed once), or None without one."""
        if self.elevation is None:
            return None
        if self._slope is None:
            self._slope = horn_slope_deg(self.elevation, self.grid.res_x, self.grid.res_y)
        return self._slope

    def sea(self) -> np.ndarray | None:
        """Cells at or below the sea level (None without elevation or sea level)."""
        if self.elevation is None or self.sea_level_m is None:
            return None
        return self.elevation <= self.sea_level_m

    def manifest(self) -> dict:
        present = {
            name: spec[0]
            for name, spec in LAYER_FILES.items()
            if getattr(self, _ATTRS[name]) is not None
        }
        return {
            "format": FORMAT, "version": FORMAT_VERSION,
            "created_by": f"costrasterkit {__version__}",
            "crs": self.grid.crs_name, "resolution_m": (
                self.grid.resolution_m if self.grid.square else [self.grid.res_x, self.grid.res_y]
            ),
            "shape": list(self.grid.shape), "bounds": list(self.grid.bounds),
            "layers": present, "sea_level_m": self.sea_level_m,
            "feature_classes": [
                {k: v for k, v in vars(c).items() if v is not None} for c in self.classes
            ],
            "sources": list(self.sources),
        }  # fmt: skip


_ATTRS = {"elevation": "elevation", "forest": "forest_pct", "features": "features"}


def write_stack(out: Path, layers: Layers) -> None:
    """Write ``layers`` as the folder ``out`` (``<area>.layers``), atomically."""
    out = Path(out)
    if out.suffix != STACK_SUFFIX:
        raise BuildError(f"a layer stack is a folder named AREA{STACK_SUFFIX}, not {out.name}")

    def write(folder: Path) -> None:
        for name, (file, dtype, nodata, predictor) in LAYER_FILES.items():
            array = getattr(layers, _ATTRS[name])
            if array is not None:
                write_geotiff(
                    folder / file,
                    array.astype(dtype, copy=False),
                    layers.grid,
                    nodata=nodata,
                    predictor=predictor,
                )
        (folder / MANIFEST).write_text(json.dumps(layers.manifest(), indent=2) + "\n")

    write_folder_atomically(out, write, MANIFEST)


def read_stack(folder: Path) -> Layers:
    """Read a layer stack; a :class:`BuildError` naming the file if anything is off."""
    folder = Path(folder)
    manifest_path = folder / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError) as exc:
        raise BuildError(f"layer stack {folder}: cannot read {MANIFEST} ({exc})") from exc
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise BuildError(f"layer stack {folder}: {MANIFEST} is not a {FORMAT} manifest")
    if manifest.get("version") != FORMAT_VERSION:
        raise BuildError(
            f"layer stack {folder}: manifest version {manifest.get('version')!r} "
            f"is not {FORMAT_VERSION}; rebuild it with this costrasterkit"
        )
    files = manifest.get("layers") or {}
    unknown = sorted(set(files) - set(LAYER_FILES))
    if unknown or not files:
        raise BuildError(
            f"layer stack {folder}: layers {unknown or 'none'} in {MANIFEST}; "
            f"expected some of {sorted(LAYER_FILES)}"
        )
    arrays: dict[str, Any] = {}
    grid: Grid | None = None
    for name, file in files.items():
        array, file_grid = _read_layer(folder / file, LAYER_FILES[name][1])
        if grid is not None and file_grid != grid:
            raise BuildError(
                f"layer stack {folder}: {file} is not on the grid of the other "
                "layers; rebuild the stack"
            )
        grid, arrays[_ATTRS[name]] = file_grid, array
    try:
        classes = tuple(FeatureClass(**c) for c in manifest.get("feature_classes", []))
    except TypeError as exc:
        raise BuildError(
            f"layer stack {folder}: bad feature_classes in {MANIFEST} ({exc})"
        ) from exc
    _check_classes(classes, folder)
    assert grid is not None  # files is not empty
    if classes and "features" not in arrays:
        raise BuildError(f"layer stack {folder}: feature classes listed but no features layer")
    sea = manifest.get("sea_level_m")
    if sea is not None and not (isinstance(sea, int | float) and math.isfinite(sea)):
        raise BuildError(f"layer stack {folder}: sea_level_m {sea!r} is not a number")
    return Layers(
        grid=grid,
        classes=classes,
        sea_level_m=sea,
        sources=tuple(manifest.get("sources", [])),
        **arrays,
    )


def _read_layer(path: Path, dtype: str) -> tuple[np.ndarray, Grid]:
    try:
        with rasterio.open(path) as src:
            if src.count != 1 or src.dtypes[0] != dtype or src.crs is None:
                raise BuildError(
                    f"layer {path}: expected one {dtype} band with a CRS, got "
                    f"{src.count} band(s) of {src.dtypes[0]}, CRS {src.crs}"
                )
            t = src.transform
            if t.b or t.d or t.a != -t.e:
                raise BuildError(f"layer {path}: not a north-up grid of square cells")
            return src.read(1), Grid(src.crs, t, src.width, src.height)
    except RasterioIOError as exc:
        raise BuildError(f"layer {path}: cannot be read as a raster ({exc})") from exc


def _check_classes(classes: tuple[FeatureClass, ...], where: Path | str) -> None:
    bits = [c.bit for c in classes]
    if len(set(bits)) != len(bits) or any(not 0 <= b < MAX_CLASSES for b in bits):
        raise BuildError(f"{where}: feature class bits {bits} must be distinct, 0..31")
    bad = [c.kind for c in classes if c.kind not in KINDS]
    if bad:
        raise BuildError(f"{where}: feature class kinds {bad} are not one of {KINDS}")
