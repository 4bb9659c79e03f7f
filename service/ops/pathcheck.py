"""Check an instructor's path before a unit is sent along it.

For each leg between consecutive way points: is the straight line passable (no NO-GO
cell, and unless ``corner_cutting`` no diagonal squeeze between two NO-GO cells)? If
so, its travel time is the time-step walk along the straight cells at top speed; if
not, where the unit would first be stopped (the point on the shared edge and the cell
it cannot enter), and the least-cost detour between the leg's ends with its way
points (:func:`service.engine.waypoints.safe_waypoints`), sought with the request's
options (neighbours, slope distance; with ``slope_distance`` the straight legs are
walked on 3-D lengths too).
"""

from __future__ import annotations

import math

from service.engine.line import straight_line_cells
from service.engine.paths import step_lengths
from service.engine.resistance import time_step_walk
from service.engine.waypoints import safe_waypoints
from service.errors import EndpointNoGo, NoRoute, RequestTooLarge
from service.ops.endpoints import Endpoints, cell_echo, locate_all, view_around
from service.ops.geojson import line_feature
from service.ops.objective import objective_fields, require_layers, require_time
from service.ops.options import Limits, RouteOptions
from service.ops.paths import graph_of, least_cost, objective_cost, real_cost, route_fields


def path_check(
    raster,
    waypoints,
    options: RouteOptions,
    limits: Limits,
    *,
    max_speed_mps,
    crs=None,
    epsilon_m=12.5,
    geojson=False,
) -> dict:
    """Each leg's straight passability and time, and detours for the blocked ones (sought
    with ``options.objective`` when given, which must name layers the raster has)."""
    if options.objective is not None:
        require_layers(raster, options.objective)
        require_time(raster, options.objective)
    located = locate_all(raster, waypoints, crs, "waypoints")
    cells = [cell for cell, _ in located]
    at = [point for _, point in located]  # the way points themselves (detours, snapping)
    legs = [
        _leg(raster, i, Endpoints(a, b, *at[i : i + 2]), options, limits, max_speed_mps, epsilon_m)
        for i, (a, b) in enumerate(zip(cells[:-1], cells[1:]))
    ]
    passable = [leg for leg, _ in legs if leg["passable"]]
    blocked = [leg for leg, _ in legs if not leg["passable"]]
    straight = sum((leg["straight_time_s"] for leg in passable), 0.0)
    detoured = all(leg["detour"] is not None for leg in blocked)
    summary = {
        "raster": raster.name,
        "crs": raster.crs_name,
        **options.echo(),
        "objective": options.objective_echo(),
        "max_speed_mps": max_speed_mps,
        "epsilon_m": epsilon_m,
        "leg_count": len(legs),
        "all_passable": not blocked,
        "blocked_legs": [leg["leg"] for leg in blocked],
        "straight_time_s": straight,
        "total_time_s": (
            straight + sum(leg["detour"]["travel_time_s"] for leg in blocked) if detoured else None
        ),
    }
    if geojson:
        return {
            "type": "FeatureCollection",
            "properties": summary,
            "features": [f for _, features in legs for f in features],
        }
    return {**summary, "legs": [leg for leg, _ in legs]}


def _leg(raster, index, ends, options: RouteOptions, limits: Limits, vmax, epsilon_m):
    """``(leg fields, GeoJSON features of the leg and its detour)``."""
    view, local = view_around(raster, ends)
    graph = graph_of(view, options)
    cells = straight_line_cells(local.start, local.dest)
    step = time_step_walk(
        cells,
        view.grid,
        view.sampling,
        vmax,
        math.inf,
        options.corner_cutting,
        elevation=graph.elevation,
    )
    passable = step.reached_destination
    first_no_go = None
    if not passable:
        assert step.blocked_cell is not None  # a straight walk stops only at NO-GO
        x, y = view.cell_centre(*step.position)
        first_no_go = {
            "point": [x, y],
            "cell": cell_echo(view, step.blocked_cell),
            "reason": step.blocked_reason,
            "distance_m": step.distance_m,
        }
    leg = {
        "leg": index,
        "start_cell": cell_echo(view, local.start),
        "destination_cell": cell_echo(view, local.dest),
        "passable": passable,
        "straight_length_m": float(step_lengths(cells, view.sampling, graph).sum()),
        "straight_time_s": step.time_s if passable else None,
        "first_no_go": first_no_go,
        "detour": None,
        "detour_error": None,
    }
    features = []
    if not passable:
        try:
            found = least_cost(raster, ends, options, limits)
        except (EndpointNoGo, NoRoute, RequestTooLarge) as exc:
            leg["detour_error"] = {"code": exc.code, "detail": exc.detail}
        else:
            path, detour_view = found.cells, found.view
            xy = detour_view.cell_centres(path[:, 0], path[:, 1])
            xy = xy[safe_waypoints(path, xy, epsilon_m, detour_view.no_go, options.corner_cutting)]
            real = real_cost(found)
            leg["detour"] = {
                **route_fields(detour_view, path, real, vmax, found.graph),
                "waypoints": xy.tolist(),
                **found.snapped.echo(),
            }
            if options.objective is not None:
                total = objective_cost(found, options)
                terms = objective_fields(found, options, vmax, path, found.points, total, real)
                leg["detour"].update(terms)
            features.append(
                line_feature(detour_view, xy, {"role": "detour", "leg": index, **leg["detour"]})
            )
    ends_xy = view.cell_centres(cells[[0, -1], 0], cells[[0, -1], 1])
    features.insert(0, line_feature(view, ends_xy, {"role": "leg", **leg}))
    return leg, features
