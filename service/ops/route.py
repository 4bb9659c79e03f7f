"""Routes: the least-cost path, its way points, alternatives, and routes out of sight.

One operation serves ``/route``, ``/waypoints`` and ``/route/concealed``: the options
say how the path is sought (neighbours, corner cutting, slope distance, exposure to
observers) and how many routes are wanted; ``epsilon_m`` asks for way points instead of
the full path. The main fields are always those of the least-cost route, measured on
the real raster; with ``alternatives.count > 1`` the answer lists every route found
(the optimum first), each costed on the real raster too. On a raster read window by
window, alternatives are sought inside the window that proved the optimum.
"""

from __future__ import annotations

import numpy as np

from service.engine.alternatives import alternative_paths
from service.engine.paths import line_cost, path_cost, step_lengths, step_means
from service.engine.viewshed import exposed_grid
from service.engine.waypoints import safe_waypoints, safe_waypoints_exact
from service.ops.endpoints import locate
from service.ops.geojson import line_feature
from service.ops.objective import objective_fields
from service.ops.options import Limits, RouteOptions
from service.ops.paths import Found, least_cost, path_xy, real_cost, route_fields, summary


def route(
    raster,
    start,
    dest,
    options: RouteOptions,
    limits: Limits,
    *,
    crs=None,
    max_speed_mps=None,
    epsilon_m=None,
    geojson=False,
) -> dict:
    """The least-cost route: summary plus the cell-centre path, or (with ``epsilon_m``)
    its way points; a GeoJSON Feature, or with alternatives a FeatureCollection."""
    found = least_cost(raster, locate(raster, start, dest, crs), options, limits, crs=crs)
    return _answer(found, options, limits, max_speed_mps, epsilon_m, geojson, concealed=False)


def concealed_route(
    raster,
    start,
    dest,
    options: RouteOptions,
    limits: Limits,
    *,
    crs=None,
    max_speed_mps=None,
    epsilon_m=None,
    geojson=False,
) -> dict:
    """A route with ``options.exposure``: always the full path, and with ``epsilon_m``
    its way points as well (as ``/route/concealed`` answers)."""
    found = least_cost(raster, locate(raster, start, dest, crs), options, limits, crs=crs)
    answer = _answer(found, options, limits, max_speed_mps, None, geojson, concealed=True)
    if epsilon_m is None or options.alternatives.count > 1:
        return answer
    waypoints = _points(found, found.polyline, options, limits, epsilon_m).tolist()
    if geojson:
        answer["properties"].update(epsilon_m=epsilon_m, waypoints=waypoints)
        return answer
    return {**answer, "epsilon_m": epsilon_m, "waypoints": waypoints}


def _answer(
    found: Found,
    options: RouteOptions,
    limits: Limits,
    max_speed_mps,
    epsilon_m,
    geojson,
    *,
    concealed: bool,
) -> dict:
    """The answer of ``/route`` (and way points): the summary with the ``objective`` block
    (null without one); of ``/route/concealed``: the summary with its exposure fields."""
    answer = summary(found, options, max_speed_mps)
    terms = _exposure if concealed else _objective
    answer.update(
        terms(
            found, options, max_speed_mps, found.cells, found.points, found.cost, answer["cost_m"]
        )
    )
    if epsilon_m is not None:
        answer["epsilon_m"] = epsilon_m
    if options.alternatives.count > 1:
        return _with_alternatives(
            found, answer, options, limits, max_speed_mps, epsilon_m, geojson, terms
        )
    xy = _points(found, found.polyline, options, limits, epsilon_m)
    if geojson:
        return line_feature(found.view, xy, answer)
    return {**answer, ("path" if epsilon_m is None else "waypoints"): xy.tolist()}


def _points(
    found: Found, cells: np.ndarray, options: RouteOptions, limits: Limits, epsilon_m
) -> np.ndarray:
    """The path's vertices in map coordinates, or its way points (no straight leg
    crosses NO-GO). ``cells`` are cells or, when float, a polyline in centre
    coordinates from the exact start to the exact destination."""
    if epsilon_m is None:
        return path_xy(found.view, cells, limits)
    return waypoints_of(found, cells, options, epsilon_m)


def waypoints_of(found: Found, cells: np.ndarray, options: RouteOptions, epsilon_m) -> np.ndarray:
    """The way points of a path (cells, or a float polyline in centre coordinates) in
    map coordinates: Ramer-Douglas-Peucker within ``epsilon_m``, split wherever a
    straight leg would cross NO-GO."""
    view = found.view
    xy = view.cell_centres(cells[:, 0], cells[:, 1])
    if cells.dtype.kind == "f":
        grid = view.grid
        keep = safe_waypoints_exact(
            cells, xy, epsilon_m, grid.codes, grid.lut, options.corner_cutting
        )
        return xy[keep]
    return xy[safe_waypoints(cells, xy, epsilon_m, view.no_go, options.corner_cutting)]


def exposure_fields(
    found: Found,
    cells: np.ndarray,
    weighted: float,
    options: RouteOptions,
    max_speed_mps,
    line: np.ndarray | None = None,
) -> dict:
    """How much of a path's time observers see, measured on the real raster (along its
    exact polyline ``line`` when given, else along its cells' centres)."""
    assert found.seen is not None and options.exposure is not None
    view, visible = found.view, found.seen.visible
    lengths = step_lengths(cells, view.sampling, found.graph)
    cost = path_cost(cells, view.grid, view.sampling, found.graph)
    if line is not None:
        grid, graph = view.grid, found.graph
        cost = line_cost(line, grid.codes, grid.lut, view.sampling, graph)
        # Seen slowness is s * visible: the cost on s * (1 + visible) less the cost on s.
        seen_grid = exposed_grid(grid.codes, grid.lut, visible, 1.0)
        both = line_cost(line, seen_grid[0], seen_grid[1], view.sampling, graph)
        exposed = max(both - cost, 0.0)
    elif len(cells) > 1:
        seen_slowness = step_means(cells, lambda r, c: view.grid.slowness_at(r, c) * visible[r, c])
        exposed = float((lengths * seen_slowness).sum())
    else:
        exposed = 0.0
    seen_here = visible[cells[:, 0], cells[:, 1]]
    return {
        "exposure_weight": options.exposure.weight,
        "weighted_cost_m": weighted,
        "exposed_cost_m": exposed,
        "exposed_time_s": None if max_speed_mps is None else exposed / max_speed_mps,
        "exposed_share": exposed / cost if cost > 0 else float(bool(seen_here[0])),
        "visible_cells_on_path": int(seen_here.sum()),
        "observers": found.seen.observers,
    }


def _exposure(found: Found, options: RouteOptions, max_speed_mps, cells, line, weighted, _real):
    """The concealed route's exposure fields (without its observers, for an alternative)."""
    return exposure_fields(found, cells, weighted, options, max_speed_mps, line)


def _objective(found: Found, options: RouteOptions, max_speed_mps, cells, line, weighted, real):
    """The ``objective`` block (``None`` without an objective); ``real``: the path's cost
    on the real raster, its time term."""
    if options.objective is None:
        return {"objective": None}
    if found.grid is found.view.grid:  # time alone, searched on the real grid
        weighted = options.objective.time * weighted
    return objective_fields(found, options, max_speed_mps, cells, line, weighted, real)


def _with_alternatives(
    found: Found,
    answer: dict,
    options: RouteOptions,
    limits: Limits,
    max_speed_mps,
    epsilon_m,
    geojson,
    terms,
) -> dict:
    view, local, wanted = found.view, found.local, options.alternatives
    # From exact points every alternative is polished from the start point to the
    # destination point (engine.alternatives), as the optimum was found.
    exact = found.points is not None
    routes = alternative_paths(
        found.grid,
        local.start,
        local.dest,
        view.sampling,
        found.graph,
        wanted.count,
        max_stretch=wanted.max_stretch,
        max_shared=wanted.max_shared,
        corridor_cells=wanted.corridor_cells,
        optimum=(found.cells, found.cost),
        ends=(local.p, local.q) if exact else None,
        optimum_points=found.points,
    )
    extra = {**wanted.echo(), "alternatives_note": routes.note, "searches": routes.searches}
    listed = []
    for rank, alternative in enumerate(routes.routes):
        cells, line = alternative.cells, alternative.points
        if rank == 0:
            real = real_cost(found)
        elif found.grid is view.grid:
            real = alternative.cost
        elif line is not None:
            grid = view.grid
            real = line_cost(line, grid.codes, grid.lut, view.sampling, found.graph)
        else:
            real = path_cost(cells, view.grid, view.sampling, found.graph)
        fields = {
            **route_fields(view, cells, real, max_speed_mps, found.graph, line),
            "shared_share": alternative.shared_share,
        }
        if options.objective is not None:
            weighted = alternative.cost  # on the searched grid (found.cost for the optimum)
            fields.update(terms(found, options, max_speed_mps, cells, line, weighted, real))
            fields.pop("observers", None)
        shown = cells if line is None else line
        listed.append((rank, _points(found, shown, options, limits, epsilon_m), fields))
    key = "path" if epsilon_m is None else "waypoints"
    if geojson:
        features = [line_feature(view, xy, {"rank": rank, **fields}) for rank, xy, fields in listed]
        return {
            "type": "FeatureCollection",
            "features": features,
            "properties": {**answer, **extra},
        }
    routes_out = [{**fields, key: xy.tolist()} for _, xy, fields in listed]
    return {**answer, **extra, key: routes_out[0][key], "alternatives": routes_out}
