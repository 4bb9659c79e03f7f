"""Build cost rasters: DEM, forest density and map vectors -> one cost raster per unit class.

::

    inputs --pipeline.build_layers--> Layers (elevation, forest %, feature bit mask)
           --compose.compose(profile)--> uint8 cost 0..max_cost --> GeoTIFF
           --layers.write_stack--> AREA.layers/ (composed by the service at start-up)

Modules by concept: ``grid`` (target grid, :class:`BuildError`), ``dem`` (raster inputs,
Horn slope), ``vectors`` (OGR inputs, rasterizing), ``layers`` (the layer stack),
``profiles`` (unit classes), ``compose`` (the recipe), ``pipeline``, ``cli``. No FastAPI or
pydantic here.
"""

from service.build.cli import add_build_arguments, build_from_args, run_build
from service.build.compose import Composed, compose
from service.build.dem import DEFAULT_DEM, default_dem_path, horn_slope_deg, reproject_dem
from service.build.grid import MAX_CELLS, BuildError, Grid
from service.build.layers import FeatureClass, Layers, read_stack, write_stack
from service.build.pipeline import (
    BuildReport,
    build_cost_raster,
    build_layer_stack,
    build_layers,
    write_cost_raster,
)
from service.build.profiles import THESIS, Profile, Response, load_profile, parse_profile

__all__ = [
    "DEFAULT_DEM",
    "MAX_CELLS",
    "THESIS",
    "BuildError",
    "BuildReport",
    "Composed",
    "FeatureClass",
    "Grid",
    "Layers",
    "Profile",
    "Response",
    "add_build_arguments",
    "build_cost_raster",
    "build_from_args",
    "build_layer_stack",
    "build_layers",
    "compose",
    "default_dem_path",
    "horn_slope_deg",
    "load_profile",
    "parse_profile",
    "read_stack",
    "reproject_dem",
    "run_build",
    "write_cost_raster",
    "write_stack",
]
