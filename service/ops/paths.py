"""The one place a least-cost path is sought: options in, the engine for them chosen.

:func:`least_cost` takes the request's :class:`~service.ops.options.RouteOptions` whole
and picks the search: the raster's router (landmarks, reuse cache) or window search for
the 8-neighbour planar graph, the plain engine search for 16 neighbours, slope-true
distance or an objective's weighted grid (:mod:`.objective`: landmarks and the reuse
cache serve only an objective of time alone, a constant multiple of the time cost; their
bounds and trees hold for nothing else). Every engine routes from the exact start point to
the exact destination point (slope-true distance over the ground of
:mod:`service.engine.surface`). Every route-like operation calls it, so every
option reaches every answer; a combination no engine offers is refused here with
``unsupported_combination``. With ``options.snap`` it first moves an endpoint that
cannot be used to the nearest one that can (:func:`snap_ends`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.engine.astar import NO_BOUNDS
from service.engine.grid import Grid
from service.engine.knight import find_path16_points
from service.engine.paths import (
    Graph,
    line_cost,
    line_length,
    path_cost,
    shortest_path,
    step_lengths,
)
from service.engine.router import SearchNeeded
from service.errors import NoRoute, RequestTooLarge, UnsupportedCombination
from service.ops.endpoints import Endpoints, cell_echo, require_passable, view_around
from service.ops.objective import objective_grid, require_layers, require_time
from service.ops.options import Limits, RouteOptions
from service.ops.snapping import NOT_SNAPPED, Snapped, snap_ends
from service.ops.visibility import Visibility
from service.raster.files import require_elevation
from service.raster.memory import CostRaster

__all__ = [
    "NOT_SNAPPED",
    "Found",
    "SearchNeeded",
    "Snapped",
    "graph_of",
    "least_cost",
    "objective_cost",
    "path_xy",
    "real_cost",
    "route_fields",
    "snap_ends",
    "summary",
]


@dataclass(frozen=True, eq=False)
class Found:
    """A least-cost path in the cells of ``view``, with what it was sought on.

    ``cost`` is the searched cost: on ``grid``, which is the view's own unless the options'
    objective weighs more than time (``seen``: its viewshed); ``graph`` the moves it may
    make. ``points`` is the path as a polyline in the view's centre coordinates, from the
    exact start point through cell centres to the exact destination point.
    """

    view: CostRaster
    local: Endpoints
    cells: np.ndarray
    cost: float
    grid: Grid
    graph: Graph
    seen: Visibility | None = None
    points: np.ndarray | None = None
    snapped: Snapped = NOT_SNAPPED

    @property
    def polyline(self) -> np.ndarray:
        if self.points is not None:
            return self.points
        return np.asarray(self.cells, dtype=np.float64)


def graph_of(view, options: RouteOptions) -> Graph:
    """The graph ``options`` ask for on ``view`` (its elevation for slope distance)."""
    heights = require_elevation(view, "slope_distance") if options.slope_distance else None
    return Graph(options.corner_cutting, options.neighbours, heights)


def least_cost(
    raster,
    ends: Endpoints,
    options: RouteOptions,
    limits: Limits,
    *,
    crs: str | None = None,
    search: bool = True,
    fixed_start: bool = False,
) -> Found:
    """The least-cost path between the two cells, as ``options`` ask.

    ``search=False`` answers only from the reuse cache (raises ``SearchNeeded`` otherwise):
    cheap enough for the event loop. ``crs`` is that of the observers' points when the
    objective has exposure and does not name its own ``crs``. With ``options.snap`` the
    endpoints are first snapped (:func:`snap_ends`; ``fixed_start`` keeps the start where it
    is).

    Raises ``EndpointNoGo``, ``NoRoute`` (at once when NO-GO separates the endpoints),
    ``NoElevation``, ``UnsupportedCombination``, ``SearchTooLarge``, and for a raster read
    window by window ``RequestTooLarge`` if the route needs more than its window limit.
    """
    lazy = raster.storage != "memory"
    objective = options.objective
    plain = (
        options.neighbours == 8
        and not options.slope_distance
        and (objective is None or objective.time_only)
    )
    if objective is not None:  # before any search: a bad objective is the caller's error
        require_layers(raster, objective)
        require_time(raster, objective)
        if lazy and not objective.time_only:
            if objective.exposure is not None:
                require_elevation(raster, "an objective's exposure")
            raise UnsupportedCombination(
                f"an objective other than time alone is not offered on raster {raster.name!r}, "
                "which is read window by window"
            )
    if not search and (lazy or not plain):
        raise SearchNeeded
    if lazy and options.neighbours == 16:
        raise UnsupportedCombination(
            f"neighbours 16 is not offered on raster {raster.name!r}, which is read window "
            "by window; use neighbours 8"
        )
    graph = graph_of(raster, options)
    ends, snapped = snap_ends(raster, ends, options, fixed_start=fixed_start)
    view, local = view_around(raster, ends)
    require_passable(view, local.start, "start")
    require_passable(view, local.dest, "destination")
    if plain:
        view, route = raster.fast_path(
            ends.p,
            ends.q,
            options.corner_cutting,
            search=search,
            budget=limits.max_search_cells,
        )
        return Found(
            view,
            ends.within(view),
            route.cells,
            route.cost,
            view.grid,
            graph,
            points=route.polyline,
            snapped=snapped,
        )
    # A memory raster from here on. A bad objective is refused before a closed-off
    # destination is. Knight's moves only join cells that are 4-connected through
    # passable ones, so the 8-neighbour regions hold for 16 neighbours too.
    grid, seen, router = raster.grid, None, None
    if objective is not None:
        weighted = objective_grid(raster, ends, options, limits, crs)
        grid, seen, router = weighted.grid, weighted.seen, weighted.router
    _require_connected(raster, ends, options.corner_cutting)
    if graph.planar_king and router is not None:  # its own router keeps its trees
        route = router.path(ends.p, ends.q, graph.corner_cutting, budget=limits.max_search_cells)
        return Found(
            raster, ends, route.cells, route.cost, grid, graph, seen, route.polyline, snapped
        )
    # 16 neighbours, slope-true distance or the objective's 8-neighbour grid: from the
    # exact points, in a workspace of the grid's router, with the raster's landmarks.
    bounds = _landmark_bounds(raster, grid)
    with (router or raster.router).workspace() as ws:
        if graph.neighbours == 16 and graph.elevation is None:  # planar knight's moves
            found = find_path16_points(
                grid, ends.p, ends.q, raster.sampling, graph.corner_cutting, bounds, ws
            )
        else:
            found = shortest_path(
                grid, ends.p, ends.q, raster.sampling, graph, workspace=ws, bounds=bounds
            )
    return Found(raster, ends, found.cells, found.cost, grid, graph, seen, found.points, snapped)


def _landmark_bounds(raster, grid: Grid) -> tuple:
    """The raster's 8-neighbour landmark tables, once built, when ``grid`` is its own:
    they bound 16-neighbour and slope-true searches too (:func:`~.knight.move_bounds`).
    An objective's grid has none."""
    landmarks = raster.router.landmarks if grid is raster.grid else None
    return NO_BOUNDS if landmarks is None else landmarks.bounds


def _require_connected(raster, ends: Endpoints, corner_cutting: bool) -> None:
    labels = raster.components(corner_cutting)
    if labels[ends.start] != labels[ends.dest]:
        raise NoRoute(
            f"no route in raster {raster.name!r}: start and destination lie in regions "
            "separated by NO-GO cells"
            + ("" if corner_cutting else " (diagonal gaps between NO-GO cells are closed)")
        )


def objective_cost(found: Found, options: RouteOptions) -> float:
    """The searched path's objective (its cost on the objective's grid): a time-only
    objective searched on the real grid scales the cost by its time weight."""
    if options.objective is not None and found.grid is found.view.grid:
        return options.objective.time * found.cost
    return found.cost


def real_cost(found: Found) -> float:
    """The path's cost on the real raster (the searched one unless an objective weighed it)."""
    view = found.view
    if found.grid is view.grid:
        return found.cost
    if found.points is not None:
        grid = view.grid
        return line_cost(found.points, grid.codes, grid.lut, view.sampling, found.graph)
    return path_cost(found.cells, view.grid, view.sampling, found.graph)


def path_xy(view, cells: np.ndarray, limits: Limits) -> np.ndarray:
    """Map coordinates of the path's vertices, given as cells or as a polyline in centre
    coordinates (``RequestTooLarge`` past the limit)."""
    if len(cells) > limits.max_path_cells:
        raise RequestTooLarge(
            f"the path has {len(cells)} cells, more than the limit of {limits.max_path_cells}"
            " a response may list; ask for way points instead"
        )
    return view.cell_centres(cells[:, 0], cells[:, 1])


def route_fields(
    view,
    cells: np.ndarray,
    cost: float,
    max_speed_mps: float | None,
    graph: Graph,
    points: np.ndarray | None = None,
) -> dict:
    """Cost, travel time, length, mean resistance and cell count of a path (its
    polyline ``points`` when given, else its cells' centres)."""
    if points is not None:  # 3-D over the ground with slope distance
        length = line_length(points, view.sampling, graph)
    else:
        length = float(step_lengths(cells, view.sampling, graph).sum())
    if cost > 0:
        mean_resistance = 1.0 - length / cost
    else:
        mean_resistance = float(view.resistance_at(cells[:1, 0], cells[:1, 1])[0])
    return {
        "cost_m": cost,
        "travel_time_s": None if max_speed_mps is None else cost / max_speed_mps,
        "length_m": length,
        "mean_resistance": mean_resistance,
        "cell_count": int(len(cells)),
    }


def summary(found: Found, options: RouteOptions, max_speed_mps: float | None) -> dict:
    """The fields every route-like answer starts with, measured on the real raster."""
    view = found.view
    return {
        "raster": view.name,
        "crs": view.crs_name,
        **options.echo(),
        **route_fields(
            view, found.cells, real_cost(found), max_speed_mps, found.graph, found.points
        ),
        "start_cell": cell_echo(view, found.local.start),
        "destination_cell": cell_echo(view, found.local.dest),
        **found.snapped.echo(),
    }
