"""Layer stacks in a raster folder, composed with unit-class profiles into cost rasters.

A raster folder may hold, beside plain ``*.tif`` cost rasters, layer stacks
``<area>.layers/`` (written by ``costrasterkit build --out <area>.layers``) and a
``profiles/`` folder of ``*.toml`` / ``*.json`` unit-class profiles. At start-up each stack
is composed with each profile into the cost raster ``<area>-<profile>``: one set of layers
on disk, one raster per unit class in memory.
"""

from __future__ import annotations

from pathlib import Path

from service.build.compose import compose
from service.build.grid import BuildError
from service.build.layers import STACK_SUFFIX, read_stack
from service.build.profiles import Profile, load_profile
from service.engine.router import RouterConfig
from service.errors import RasterLoadError
from service.raster.memory import NAME_PATTERN, CostRaster
from service.raster.stacklayers import StackLayers

__all__ = ["STACK_SUFFIX", "compose_stack", "load_profiles", "load_stacks", "stack_paths"]

PROFILES_FOLDER = "profiles"
PROFILE_SUFFIXES = (".toml", ".json")


def stack_paths(folder: Path) -> list[Path]:
    """The layer stacks (folders ``*.layers``) in ``folder``, sorted."""
    return sorted(p for p in Path(folder).glob(f"*{STACK_SUFFIX}") if p.is_dir())


def load_profiles(folder: Path) -> list[Profile]:
    """Every profile file in ``folder``; a :class:`RasterLoadError` naming a bad one."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RasterLoadError(
            f"profiles folder {str(folder)!r} does not exist; layer stacks need unit-class "
            "profiles (put *.toml files there or pass --profiles DIR)"
        )
    paths = sorted(p for p in folder.iterdir() if p.suffix.lower() in PROFILE_SUFFIXES)
    if not paths:
        raise RasterLoadError(f"profiles folder {str(folder)!r} holds no *.toml or *.json file")
    try:
        profiles = [load_profile(p) for p in paths]
    except BuildError as exc:
        raise RasterLoadError(str(exc)) from None
    names = [p.name for p in profiles]
    if len(set(names)) != len(names):
        raise RasterLoadError(
            f"profiles folder {str(folder)!r}: two profiles share a name ({', '.join(names)})"
        )
    return profiles


def compose_stack(
    path: Path, profiles: list[Profile], routing: RouterConfig | None = None
) -> dict[str, CostRaster]:
    """The cost rasters ``<area>-<profile>`` of one layer stack."""
    path = Path(path)
    area = path.name.removesuffix(STACK_SUFFIX)
    if not NAME_PATTERN.match(area):
        raise RasterLoadError(
            f"layer stack {str(path)!r}: {area!r} is not a valid raster name; rename it to "
            "lower-case letters, digits, '_' or '-'"
        )
    try:
        layers = read_stack(path)
    except BuildError as exc:
        raise RasterLoadError(str(exc)) from None
    rasters = {}
    stacked = StackLayers.of(layers, path.name)
    for profile in profiles:
        name = f"{area}-{profile.name}"
        composed = compose(layers, profile)
        rasters[name] = CostRaster(
            name=name,
            values=composed.cost,
            transform=layers.grid.transform,
            crs=layers.grid.crs,
            max_cost=profile.max_cost,
            elevation=_heights(layers),
            source=f"{path.name} + {PROFILES_FOLDER}/{profile.source or profile.name}",
            routing=routing or RouterConfig(),
            layers=stacked,
        )
    return rasters


def _heights(layers):
    """The stack's elevation as read-only float32 (shared by every profile), or None."""
    if layers.elevation is None:
        return None
    heights = layers.elevation.astype("float32", copy=False)
    heights.setflags(write=False)
    return heights


def load_stacks(folder: Path, profiles_folder: Path | None = None) -> dict[str, CostRaster]:
    """Compose every stack in ``folder`` with every profile (``folder/profiles`` by default)."""
    paths = stack_paths(folder)
    if not paths:
        return {}
    profiles = load_profiles(profiles_folder or Path(folder) / PROFILES_FOLDER)
    rasters: dict[str, CostRaster] = {}
    for path in paths:
        rasters.update(compose_stack(path, profiles))
    return rasters
