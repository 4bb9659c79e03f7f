"""Layers + a profile -> one cost raster (integers 0..max_cost, ``max_cost`` = NO-GO).

Order of precedence, per cell:

1. unknown elevation (nodata, outside the DEM, or a Horn window touching it): NO-GO;
2. terrain: the slope and forest responses, added (additive) or multiplied
   (multiplicative); a response's ``no_go_at`` makes the cell NO-GO;
3. area classes (``--no-go`` inputs and ``sea``): ``no_go``, or a number added or
   multiplied in; several classes in one cell all apply;
4. roads: a ``go`` road class sets the value to 0 cost (coefficient 1), a numeric one to
   that number, the best road in the cell wins; a road overrides 2 and 3 except NO-GO
   areas not listed in ``roads_cross`` (a road does not cut through a building).

Then additive values are clipped to ``0..max_cost - 1`` and rounded; multiplicative
coefficients become ``round((1 - prod(c)) * max_cost)``, a product of 0 being NO-GO.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from service.build.layers import Layers
from service.build.profiles import THESIS, Profile


@dataclass(frozen=True)
class Composed:
    """A composed cost raster and what went into it."""

    cost: np.ndarray  # uint8
    no_go: np.ndarray  # bool
    on_road: np.ndarray  # bool: cells whose value a road set
    recipe: str

    @property
    def share_no_go(self) -> float:
        return float(self.no_go.mean())

    @property
    def share_road(self) -> float:
        return float(self.on_road.mean())


def compose(layers: Layers, profile: Profile = THESIS) -> Composed:
    """The cost raster of ``profile`` on ``layers`` (see the module docstring for the rules)."""
    shape = layers.grid.shape
    slope = layers.slope_deg()
    unknown = np.isnan(slope) if slope is not None else np.zeros(shape, dtype=bool)
    slope_deg = np.zeros(shape) if slope is None else np.nan_to_num(slope)
    density = (
        np.zeros(shape)
        if layers.forest_pct is None
        else layers.forest_pct.astype(np.float64) / 100.0
    )
    from_slope, from_forest = profile.slope(slope_deg), profile.forest(density)
    if profile.additive:
        value = from_slope + from_forest
    else:
        value = np.clip(from_slope, 0.0, 1.0) * np.clip(from_forest, 0.0, 1.0)
    no_go = unknown.copy()
    for response, x in ((profile.slope, slope_deg), (profile.forest, density)):
        limit = response.no_go(x)
        if limit is not None:
            no_go |= limit
    blocks_roads = unknown.copy()
    for name, mask in _areas(layers):
        effect = profile.area_effect(name)
        if effect == "terrain":
            continue
        if effect == "no_go" or (not profile.additive and effect == 0):
            no_go |= mask
            if name not in profile.roads_cross:
                blocks_roads |= mask
        elif profile.additive:
            value[mask] += effect
        else:
            value[mask] *= effect
    road_value = _road_values(layers, profile)
    on_road = ~np.isnan(road_value) & ~blocks_roads
    value[on_road] = road_value[on_road]
    no_go[on_road] = False
    if profile.additive:
        cost = value
    else:
        no_go |= value <= 0
        cost = (1.0 - value) * profile.max_cost
    top = profile.max_cost - 1
    cost = np.rint(np.clip(cost, 0, top)).astype(np.uint8)
    cost[no_go] = profile.max_cost
    return Composed(cost=cost, no_go=no_go, on_road=on_road, recipe=recipe(layers, profile))


def _areas(layers: Layers) -> list[tuple[str, np.ndarray]]:
    areas = [(c.name, layers.mask(c)) for c in layers.of_kind("area")]
    sea = layers.sea()
    if sea is not None:
        areas.append(("sea", sea))
    return areas


def _road_values(layers: Layers, profile: Profile) -> np.ndarray:
    """The best road's value per cell (NaN off the roads that count for this profile)."""
    best = np.full(layers.grid.shape, np.nan)
    pick = np.fmin if profile.additive else np.fmax
    for road in layers.of_kind("road"):
        effect = profile.road_effect(road.name)
        if effect == "terrain":
            continue
        number = (0.0 if profile.additive else 1.0) if effect == "go" else float(effect)
        mask = layers.mask(road)
        best[mask] = pick(best[mask], number)
    return best


def is_thesis(profile: Profile) -> bool:
    return dataclasses.replace(profile, max_cost=THESIS.max_cost) == THESIS


def recipe(layers: Layers, profile: Profile) -> str:
    """The ``COSTRASTERKIT_RECIPE`` tag: the formula in words."""
    if not is_thesis(profile):
        return profile.describe()
    top, max_cost = profile.max_cost - 1, profile.max_cost
    terms = (["slope_deg(horn)"] if layers.elevation is not None else []) + (
        ["30*forest_density"] if layers.forest_pct is not None else []
    )
    parts = [f"{' + '.join(terms) or '0'} clip 0..{top} rounded"]
    if layers.elevation is not None:
        sea = "" if layers.sea_level_m is None else f"height<={layers.sea_level_m:g} m or "
        parts.append(f"{sea}nodata -> {max_cost}")
    areas = [c.name for c in layers.of_kind("area")]
    if areas:
        parts.append(f"areas {','.join(areas)} -> {max_cost}")
    if layers.of_kind("road"):
        parts.append(f"roads -> 0 (crossing {','.join(profile.roads_cross)})")
    return "; ".join(parts)
