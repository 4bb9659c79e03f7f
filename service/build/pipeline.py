"""From input files to :class:`Layers` to cost rasters or a layer stack on disk."""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rasterio.crs import CRS
from rasterio.warp import Resampling

from service.build import vectors
from service.build.compose import compose, is_thesis
from service.build.dem import FOREST_HINT, RasterInput, open_raster_input, read_onto_grid
from service.build.grid import Bounds, BuildError, Grid, target_crs, target_grid
from service.build.layers import MAX_CLASSES, FeatureClass, Layers, write_stack
from service.build.output import write_file_atomically, write_geotiff
from service.build.profiles import THESIS, Profile
from service.build.progress import QUIET, Progress

_CLASS_SPEC = re.compile(r"^([a-z0-9_-]+)=(.+)$")
FOREST_UNITS = {"fraction": 1.0, "percent": 100.0}


@dataclass(frozen=True)
class BuildReport:
    """What one written cost raster (or stack) holds."""

    out_path: str
    shape: tuple[int, int]
    crs: str
    resolution_m: float | tuple[float, float]
    bounds: Bounds
    share_no_go: float
    max_cost: int
    profile: str = THESIS.name
    share_road: float = 0.0
    notes: tuple[str, ...] = ()


def build_layers(
    *,
    dem_path: str | os.PathLike[str] | None = None,
    forest_path: str | os.PathLike[str] | None = None,
    forest_units: str = "fraction",
    vegetation_paths: tuple[str, ...] = (),
    vegetation_density: dict[str, float] | None = None,
    no_go_paths: tuple[str, ...] = (),
    go_paths: tuple[str, ...] = (),
    road_attribute: str = "highway",
    road_widths_m: dict[str, float] | None = None,
    sea_level_m: float | None = None,
    crs: str | CRS | None = None,
    resolution_m: float | None = None,
    bounds: Bounds | None = None,
    progress: Progress = QUIET,
) -> Layers:
    """Read every input onto one grid.

    The grid: ``crs`` (default the DEM's if projected, else the forest raster's, else an
    error asking for one), ``resolution_m`` (default the pixel size of a raster input
    already in that CRS), ``bounds`` (default the overlap of the raster inputs, or with
    vectors only the union of their extents), snapped outward to whole cells.
    ``no_go_paths`` are ``PATH`` (class = file stem) or ``CLASS=PATH``.

    Raises
    ------
    BuildError
        One line naming the input and the fix: a missing or unreadable file, vectors that
        miss the grid, a geographic grid, options that do not go together.
    """
    if not (dem_path or forest_path or vegetation_paths or no_go_paths or go_paths):
        raise BuildError(
            "nothing to build from; pass --dem, --forest, --vegetation, --no-go or --go"
        )
    if sea_level_m is not None and not dem_path:
        raise BuildError("incompatible options: --sea-level needs --dem (heights to compare)")
    if forest_path and vegetation_paths:
        raise BuildError(
            "incompatible options: --forest and --vegetation both give the forest "
            "density; pass one of them"
        )
    if forest_units not in FOREST_UNITS:
        raise BuildError(f"forest units {forest_units!r} must be one of {', '.join(FOREST_UNITS)}")
    if sea_level_m is not None and not np.isfinite(sea_level_m):
        raise BuildError(f"sea level must be a finite height in metres, got {sea_level_m!r}")
    rasters = [open_raster_input(dem_path)] if dem_path else []
    if forest_path:
        rasters.append(open_raster_input(forest_path, "forest raster", FOREST_HINT))
    target = target_crs(crs, rasters)
    with progress.stage(
        "reading vectors", len(vegetation_paths) + len(no_go_paths) + len(go_paths)
    ) as bar:
        veg = _read_all(
            vegetation_paths, target, vectors.VEGETATION_ATTRIBUTES, "--vegetation", bar
        )
        areas = [_read_area(spec, target) for spec in no_go_paths]
        bar.update(len(areas))
        roads = _read_all(go_paths, target, (road_attribute,), "--go", bar)
    vector_layers = veg + [layer for _, layer in areas] + roads
    grid = target_grid(target, resolution_m, bounds, rasters, vector_layers)
    if bounds is not None or rasters:
        for layer in vector_layers:
            vectors.check_on_grid(layer, grid)
    notes = [n for n in (layer.note() for layer in vector_layers) if n]
    elevation = forest = None
    if dem_path:
        with progress.stage("reprojecting DEM") as bar:
            elevation = read_onto_grid(rasters[0], grid)  # float64: stacks keep float32
            bar.update()
        sea_level_m = 0.0 if sea_level_m is None else float(sea_level_m)
    if forest_path:
        with progress.stage("reprojecting forest") as bar:
            forest = _forest_density(rasters[-1], grid, forest_units)
            bar.update()
    elif veg:
        with progress.stage("rasterizing vegetation") as bar:
            table = {**vectors.DEFAULT_VEGETATION_DENSITY, **(vegetation_density or {})}
            forest, veg_notes = vectors.density_raster(veg, table, grid)
            notes += veg_notes
            bar.update()
    classes, features = _features(areas, roads, road_widths_m, grid, progress)
    sources = [r.source for r in rasters] + [layer.path for layer in vector_layers]
    return Layers(
        grid=grid, elevation=elevation,
        forest_pct=None if forest is None else np.rint(forest * 100).astype(np.uint8),
        features=features, classes=classes, sea_level_m=sea_level_m if dem_path else None,
        sources=tuple(os.path.basename(s) for s in sources), notes=tuple(notes),
    )  # fmt: skip


def _read_all(paths, crs, attributes, flag, bar) -> list[vectors.VectorLayer]:
    layers = []
    for path in paths:
        fallback = "road" if flag == "--go" else "unknown"
        layers.append(vectors.read_vectors(path, crs, attributes, fallback, flag))
        bar.update()
    return layers


def _read_area(spec: str, crs: CRS) -> tuple[str, vectors.VectorLayer]:
    text = os.fspath(spec)
    match = _CLASS_SPEC.match(text)
    if match and not Path(text).exists():
        name, path = match.groups()
    else:
        path = text
        name = re.sub(r"[^a-z0-9_-]", "_", Path(text.split("!")[-1]).stem.lower())
    layer = vectors.read_vectors(path, crs, (), name, "--no-go")
    return name, layer


def _features(areas, roads, road_widths_m, grid, progress):
    widths = {**vectors.DEFAULT_ROAD_WIDTHS_M, **(road_widths_m or {})}
    groups: dict[tuple[str, str], list] = {}
    for name, layer in areas:
        groups.setdefault(("area", name), []).append(layer)
    for layer in roads:
        for name in dict.fromkeys(layer.classes):
            groups.setdefault(("road", name), []).append(layer)
    if not groups:
        return (), None
    if len(groups) > MAX_CLASSES:
        raise BuildError(
            f"{len(groups)} feature classes ({', '.join(n for _, n in groups)}) exceed "
            f"{MAX_CLASSES}; pass fewer --no-go files or a --road-attribute with fewer values"
        )
    features = np.zeros(grid.shape, dtype=np.uint32)
    classes = []
    with progress.stage("rasterizing features", len(groups)) as bar:
        for bit, ((kind, name), layers) in enumerate(groups.items()):
            if kind == "area":
                mask = vectors.burn(np.concatenate([x.geometries for x in layers]), grid)
                width = None
            else:
                width = vectors.road_width_m(name, widths)
                geoms = np.concatenate([x.geometries[x.classes == name] for x in layers])
                mask = vectors.burn_roads(geoms, width, grid)
            features[mask] |= np.uint32(1 << bit)
            source = ",".join(os.path.basename(x.path) for x in layers)
            classes.append(FeatureClass(kind, name, bit, source, width))
            bar.update()
    return tuple(classes), features


def _forest_density(raster: RasterInput, grid: Grid, units: str) -> np.ndarray:
    values = read_onto_grid(raster, grid, Resampling.average)
    scale = FOREST_UNITS[units]
    valid = values[~np.isnan(values)]
    low, high = float(valid.min()), float(valid.max())
    if low < 0 or high > scale * (1 + 1e-6):
        other = "percent" if units == "fraction" else "fraction"
        raise BuildError(
            f"forest raster {raster.source} holds {low:g}..{high:g}, outside 0..{scale:g} for "
            f"--forest-units {units}; pass --forest-units {other} or rescale it"
        )
    return np.clip(np.nan_to_num(values) / scale, 0.0, 1.0)  # nodata: no forest


def resolve_profile(profile: Profile | None, max_cost: int | None) -> Profile:
    """The profile to compose with; ``max_cost`` only retunes the built-in thesis recipe."""
    if max_cost is not None and (
        isinstance(max_cost, bool) or not isinstance(max_cost, int) or not 1 <= max_cost <= 255
    ):
        raise BuildError(
            f"max_cost must be an integer in 1..255 (stored as bytes), got {max_cost!r}"
        )
    if profile is None:
        return THESIS if max_cost is None else dataclasses.replace(THESIS, max_cost=max_cost)
    if max_cost is not None and max_cost != profile.max_cost:
        raise BuildError(
            f"incompatible options: --max-cost {max_cost} with --profile "
            f"{profile.source or profile.name}; set max_cost in the profile"
        )
    return profile


def write_cost_raster(out: str | os.PathLike[str], layers: Layers, profile: Profile) -> BuildReport:
    """Compose ``profile`` on ``layers`` and write a uint8 GeoTIFF at ``out``, atomically."""
    composed = compose(layers, profile)
    if composed.no_go.all():
        raise BuildError(
            f"every cell would be NO-GO for profile {profile.name} (height <= sea level, "
            "nodata or NO-GO features); check --sea-level, --bounds and the inputs"
        )
    tags = {
        "COSTRASTERKIT_MAX_COST": str(profile.max_cost),
        "COSTRASTERKIT_RECIPE": composed.recipe,
        "COSTRASTERKIT_SOURCES": ",".join(layers.sources),
    }
    if not is_thesis(profile):
        tags["COSTRASTERKIT_PROFILE"] = profile.name
    out = Path(out)
    write_file_atomically(out, lambda tmp: write_geotiff(tmp, composed.cost, layers.grid, tags))
    return _report(
        out, layers, profile.max_cost, profile.name, composed.share_no_go, composed.share_road
    )


def _report(out, layers, max_cost, profile, share_no_go, share_road) -> BuildReport:
    return BuildReport(
        out_path=os.fspath(out),
        shape=layers.grid.shape,
        crs=layers.grid.crs_name,
        resolution_m=(
            layers.grid.resolution_m
            if layers.grid.square
            else (layers.grid.res_x, layers.grid.res_y)
        ),
        bounds=layers.grid.bounds,
        share_no_go=share_no_go,
        max_cost=max_cost,
        profile=profile,
        share_road=share_road,
        notes=layers.notes,
    )


def build_cost_raster(
    out_path: str | os.PathLike[str],
    *,
    profile: Profile | None = None,
    max_cost: int | None = None,
    progress: Progress = QUIET,
    **inputs,
) -> BuildReport:
    """Build the layers from ``inputs`` (see :func:`build_layers`) and write one cost raster.

    Without ``profile`` the thesis recipe: ``cost = slope_deg + 30 * forest_density``
    clipped to ``max_cost - 1`` (default 90), NO-GO features ``max_cost``, roads 0. The
    file is written beside ``out_path`` and moved into place: a failed build leaves
    neither output nor temporary file.

    Raises
    ------
    BuildError
        As :func:`build_layers`; code ``"build_output"`` if the file cannot be written.
    """
    chosen = resolve_profile(profile, max_cost)
    layers = build_layers(progress=progress, **inputs)
    return write_cost_raster(out_path, layers, chosen)


def build_layer_stack(
    out_path: str | os.PathLike[str], *, progress: Progress = QUIET, **inputs
) -> BuildReport:
    """Build the layers from ``inputs`` and write them as a layer stack ``<area>.layers``."""
    layers = build_layers(progress=progress, **inputs)
    with progress.stage("writing layer stack") as bar:
        write_stack(Path(out_path), layers)
        bar.update()
    return _report(out_path, layers, THESIS.max_cost, "", 0.0, 0.0)
