"""Objectives: routes that minimise more than travel time.

An objective ``{time: a, exposure: {weight: b, observers}, layer: {name: w, ...}}``
gives each passable cell the multiplier

    m = a + b * seen + sum_l w_l * layer_l        (seen: 1 if an observer sees the cell)

and the route minimises the cost on the slowness ``slowness * m``: each step costs its
length in every cell it crosses times that cell's ``slowness * m`` (the half/half rule of
the model). Since that is linear in ``m``, the route's objective is

    total = a * T + b * E + sum_l w_l * L_l

with ``T`` the route's cost on the real raster (GO-equivalent metres; ``T / vmax`` is its
travel time), ``E`` the part of it spent in seen cells, and ``L_l`` the time-integral of
layer ``l`` along it (the cost on ``slowness * layer_l``). Every weight may be negative
(a layer to seek rather than avoid) as long as ``m > 0`` on every passable cell the route
could use: otherwise ``invalid_objective`` names the cell and the terms there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.engine.grid import Grid
from service.engine.objective import (
    masked_grid,
    multiplied_grid,
    path_window,
    scaled_grid,
    valued_grid,
)
from service.engine.paths import path_cost
from service.engine.segments import polyline_cost
from service.errors import InvalidObjective, NoLayers, UnknownLayer, UnsupportedCombination
from service.ops.endpoints import Endpoints
from service.ops.options import Limits, Objective, RouteOptions
from service.ops.visibility import Visibility, visibility


@dataclass(frozen=True, eq=False)
class Weighted:
    """The grid an objective searches, and the viewshed its exposure term used."""

    grid: Grid
    seen: Visibility | None = None


def require_layers(raster, objective: Objective) -> None:
    """Every layer the objective names exists on ``raster`` (``NoLayers``, ``UnknownLayer``)."""
    if not objective.layers:
        return
    stack = getattr(raster, "layers", None)
    if stack is None:
        raise NoLayers(
            f"objective names layers ({', '.join(n for n, _ in objective.layers)}) but raster "
            f"{raster.name!r} has no layer stack; layer terms need a raster composed from "
            "one (<area>-<profile>, e.g. helsinki-infantry); GET /rasters/{name} lists its "
            "layers"
        )
    known = stack.names
    for name, _ in objective.layers:
        if name not in known:
            raise UnknownLayer(
                f"objective layer {name!r} is not a layer of raster {raster.name!r} "
                f"(stack {stack.source}); its layers: {', '.join(known) or 'none'}"
            )


def require_time(raster, objective: Objective) -> None:
    """A time-only objective needs ``time > 0``."""
    if objective.time_only and not objective.time > 0:
        raise InvalidObjective(
            f"objective time weight {objective.time:g} with no other term makes every step "
            f"of raster {raster.name!r} cost 0 or less; give time > 0"
        )


def objective_grid(
    raster, ends: Endpoints, options: RouteOptions, limits: Limits, crs: str | None
) -> Weighted:
    """The grid ``options.objective`` searches on (a memory raster).

    Raises ``NoLayers``, ``UnknownLayer``, ``InvalidObjective`` (a passable cell the start
    reaches would cost 0 or less), ``UnsupportedCombination`` (a raster read window by
    window), and what :func:`visibility` raises.
    """
    objective = options.objective
    assert objective is not None
    if raster.storage != "memory":
        raise UnsupportedCombination(
            f"an objective other than time is not offered on raster {raster.name!r}, which "
            "is read window by window"
        )
    require_layers(raster, objective)
    require_time(raster, objective)
    if objective.time_only:
        return Weighted(scaled_grid(raster.grid, objective.time))
    seen = None
    if objective.exposure is not None:
        observers_crs = objective.crs if objective.crs is not None else crs
        seen = visibility(raster, objective.exposure.observers, observers_crs, limits)
    if not objective.layers:  # two multipliers: the compact table (the concealed route's)
        assert objective.exposure is not None and seen is not None
        off, on = objective.time, objective.time + objective.exposure.weight
        _require_positive(raster, ends, options, seen, off, on)
        if off > 0 and on > 0:
            return Weighted(masked_grid(raster.grid, seen.visible, off, on), seen)
        return Weighted(multiplied_grid(raster.grid, np.where(seen.visible, on, off)), seen)
    multiplier = np.full(raster.shape, float(objective.time))
    for weight, values in term_values(raster, objective, seen):
        multiplier += weight * values
    _require_cells_positive(raster, ends, options, multiplier, seen)
    return Weighted(multiplied_grid(raster.grid, multiplier), seen)


def term_values(raster, objective: Objective, seen: Visibility | None):
    """``(weight, values)`` of each term but time, exposure first."""
    if objective.exposure is not None:
        assert seen is not None
        yield objective.exposure.weight, seen.visible.astype(np.float64)
    for name, weight in objective.layers:
        yield weight, raster.layers.values(name)


def _reach(raster, ends: Endpoints, options: RouteOptions) -> np.ndarray:
    labels = raster.components(options.corner_cutting)
    return labels == labels[ends.start]


def _require_positive(raster, ends, options, seen: Visibility, off: float, on: float) -> None:
    if off > 0 and on > 0:
        return
    bad = _reach(raster, ends, options) & np.where(seen.visible, on <= 0, off <= 0)
    if bad.any():
        at = int(np.argmax(bad))
        _refuse(raster, at, options.objective, seen, on if seen.visible.flat[at] else off)


def _require_cells_positive(raster, ends, options, multiplier, seen) -> None:
    reach = _reach(raster, ends, options)
    bad = reach & ~(multiplier > 0)
    if bad.any():
        at = int(np.argmax(bad))
        _refuse(raster, at, options.objective, seen, float(multiplier.flat[at]))


def _refuse(raster, at: int, objective, seen, m: float):
    row, col = divmod(at, raster.shape[1])
    parts = [("time", objective.time, 1.0)]
    if objective.exposure is not None:
        parts.append(("exposure", objective.exposure.weight, float(seen.visible[row, col])))
    for name, weight in objective.layers:
        value = raster.layers.values(name, (row, row + 1, col, col + 1))[0, 0]
        parts.append((f"layer {name}", weight, float(value)))
    terms = " + ".join(f"{what} {w:g} x {v:g}" for what, w, v in parts)
    worst = min(parts[1:], key=lambda p: p[1] * p[2], default=parts[0])
    x, y = raster.cell_centre(row, col)
    raise InvalidObjective(
        f"objective makes cell [col {col}, row {row}] (centre [{x:.2f}, {y:.2f}]) of raster "
        f"{raster.name!r}, which the route could use, cost {m:g} x its slowness ({terms}): "
        f"every step must cost more than 0; raise time or make the {worst[0]} weight "
        f"({worst[1]:g}) less negative"
    )


def objective_fields(
    found, options: RouteOptions, max_speed_mps, cells, line, total, time_cost
) -> dict:
    """The ``objective`` block of a route: its weights, ``total`` (the searched cost),
    ``time_cost`` (its cost on the real raster) and each other term measured along the
    route (``line``: its exact polyline, else ``cells``)."""
    objective = options.objective
    assert objective is not None
    view, graph = found.view, found.graph
    window = path_window(cells if line is None else line, view.shape)
    shift = np.array(window[::2], dtype=np.float64)

    def measured(values) -> float:
        part = valued_grid(view.grid, values, window)
        if line is not None:
            cc = graph.corner_cutting
            return polyline_cost(line - shift, part.codes, part.lut, view.sampling, cc)
        return path_cost(cells - shift.astype(np.int64), part, view.sampling, graph.window(*window))

    def seconds(cost):
        return None if max_speed_mps is None else cost / max_speed_mps

    block = {
        **objective.echo(),
        "cost_m": total,
        "total_s": seconds(total),
        "time_cost_m": time_cost,
        "time_s": seconds(time_cost),
        "exposed_cost_m": None,
        "exposed_time_s": None,
        "layer_cost_m": {},
        "layer_time_s": {},
    }
    if objective.exposure is not None:
        exposed = measured(found.seen.visible[window[0] : window[1], window[2] : window[3]])
        block.update(exposed_cost_m=exposed, exposed_time_s=seconds(exposed))
    for name, _ in objective.layers:
        cost = measured(view.layers.values(name, window))
        block["layer_cost_m"][name] = cost
        block["layer_time_s"][name] = seconds(cost)
    return {"objective": block}
