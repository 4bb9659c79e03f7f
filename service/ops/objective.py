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
from service.engine.paths import line_cost, path_cost
from service.engine.router import Router, RouterConfig
from service.errors import InvalidObjective, NoLayers, UnknownLayer, UnsupportedCombination
from service.ops.endpoints import Endpoints
from service.ops.options import Limits, Objective, RouteOptions
from service.ops.visibility import Visibility, visibility


@dataclass(frozen=True, eq=False)
class Weighted:
    """The grid an objective searches, the viewshed its exposure term used, and the
    router that keeps its search trees (``None``: search it afresh)."""

    grid: Grid
    seen: Visibility | None = None
    router: Router | None = None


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
    """The grid ``options.objective`` searches on (a memory raster), made once per
    raster, objective and observers' CRS and kept in :attr:`raster.derived` with a
    router of its own, so a unit stepping with an objective searches it only once.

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
    observers_crs = objective.crs if objective.crs is not None else crs
    prepared = raster.derived.get(
        ("objective", repr(objective), observers_crs),
        lambda: _prepare(raster, objective, observers_crs, limits),
    )
    prepared.require_positive(raster, ends, options)
    return prepared.weighted


@dataclass(eq=False)
class _Prepared:
    """An objective's grid on one raster, and the passable cells it would make cost 0 or
    less (``None``: none), with the regions holding them per corner mode."""

    weighted: Weighted
    objective: Objective
    nonpositive: np.ndarray | None
    regions: dict

    def require_positive(self, raster, ends: Endpoints, options: RouteOptions) -> None:
        if self.nonpositive is None:
            return
        cc = bool(options.corner_cutting)
        labels = raster.components(cc)
        if cc not in self.regions:
            self.regions[cc] = frozenset(np.unique(labels[self.nonpositive]).tolist())
        if int(labels[ends.start]) in self.regions[cc]:
            at = int(np.argmax(self.nonpositive & (labels == labels[ends.start])))
            seen = self.weighted.seen
            _refuse(
                raster, at, self.objective, seen, _multiplier_at(raster, self.objective, seen, at)
            )


def _prepare(raster, objective: Objective, observers_crs, limits: Limits):
    """``(_Prepared, bytes)`` for :class:`~service.raster.derived.DerivedCache`."""
    seen = None
    if objective.exposure is not None:
        seen = visibility(raster, objective.exposure.observers, observers_crs, limits)
    if not objective.layers:  # two multipliers: the compact table (the concealed route's)
        assert objective.exposure is not None and seen is not None
        off, on = objective.time, objective.time + objective.exposure.weight
        bad = None
        if not (off > 0 and on > 0):
            bad = ~raster.no_go & np.where(seen.visible, on <= 0, off <= 0)
        if off > 0 and on > 0:
            grid = masked_grid(raster.grid, seen.visible, off, on)
        else:
            grid = multiplied_grid(raster.grid, np.where(seen.visible, on, off))
    else:
        multiplier = np.full(raster.shape, float(objective.time))
        for weight, values in term_values(raster, objective, seen):
            multiplier += weight * values
        bad = ~raster.no_go & ~(multiplier > 0)
        grid = multiplied_grid(raster.grid, multiplier)
        del multiplier
    if bad is not None and not bad.any():
        bad = None
    config = RouterConfig(workspaces=1, cache_bytes=_TREES, landmarks=0)
    router = Router(grid, raster.sampling, raster.components, config)
    weighted = Weighted(grid, seen, router)
    size = grid.codes.nbytes + grid.lut.nbytes + _TREES + raster.values.size * 16
    size += 0 if seen is None else seen.visible.nbytes
    size += 0 if bad is None else bad.nbytes
    return _Prepared(weighted, objective, bad, {}), size


#: Bytes of search trees an objective's router keeps for units stepping with it.
_TREES = 32 * 1024 * 1024


def _multiplier_at(raster, objective: Objective, seen, at: int) -> float:
    row, col = divmod(at, raster.shape[1])
    m = float(objective.time)
    if objective.exposure is not None:
        m += objective.exposure.weight * float(seen.visible[row, col])
    for name, weight in objective.layers:
        m += weight * float(raster.layers.values(name, (row, row + 1, col, col + 1))[0, 0])
    return m


def term_values(raster, objective: Objective, seen: Visibility | None):
    """``(weight, values)`` of each term but time, exposure first."""
    if objective.exposure is not None:
        assert seen is not None
        yield objective.exposure.weight, seen.visible.astype(np.float64)
    for name, weight in objective.layers:
        yield weight, raster.layers.values(name)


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
            part_graph = graph.window(*window)
            return line_cost(line - shift, part.codes, part.lut, view.sampling, part_graph)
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
