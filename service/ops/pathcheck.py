"""Check an instructor's path before a unit is sent along it.

For each leg between consecutive way points: is the straight line passable (no NO-GO
cell, and unless ``corner_cutting`` no diagonal squeeze between two NO-GO cells)? If
so, its travel time is the time-step walk along the straight segment from the exact
way point to the next at top speed; if not, where the unit would first be stopped
(1 mm short of the cell it cannot enter, as a time step stops it) and that cell, and
the least-cost detour between the leg's exact ends with its way points (as the route's
way points: no straight leg of them crosses NO-GO), sought with the request's options.
With ``slope_distance`` the straight legs run over the ground (3-D lengths, the bilinear
surface of :mod:`service.engine.surface`) between the exact way points too.
"""

from __future__ import annotations

import math

import numpy as np

from service.engine.paths import line_length
from service.engine.slope_walk import slope_polyline_walk
from service.engine.walk import polyline_walk
from service.errors import EndpointNoGo, NoRoute, RequestTooLarge
from service.ops.endpoints import Endpoints, cell_echo, locate_all, view_around
from service.ops.geojson import line_feature
from service.ops.objective import objective_fields, require_layers, require_time
from service.ops.options import Limits, RouteOptions
from service.ops.paths import graph_of, least_cost, objective_cost, real_cost, route_fields
from service.ops.route import waypoints_of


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


def _straight(view, local, graph, options: RouteOptions, vmax):
    """``(walk to the end or the first NO-GO, its length, its two ends in centre
    coordinates)`` of the straight leg: from the exact way point to the exact next one
    (the walk of :func:`~service.engine.walk.polyline_walk`, stopped 1 mm short of the
    NO-GO cell it cannot enter), with slope distance over the ground."""
    line = np.array([local.p, local.q], dtype=np.float64)
    cc = options.corner_cutting
    if graph.elevation is None:
        step = polyline_walk(line, view.grid, view.sampling, vmax, math.inf, cc)
    else:
        step = slope_polyline_walk(
            line, view.grid, graph.elevation, view.sampling, vmax, math.inf, cc, graph.neighbours
        )
    return step, line_length(line, view.sampling, graph), line


def _leg(raster, index, ends, options: RouteOptions, limits: Limits, vmax, epsilon_m):
    """``(leg fields, GeoJSON features of the leg and its detour)``."""
    view, local = view_around(raster, ends)
    graph = graph_of(view, options)
    step, length, line = _straight(view, local, graph, options, vmax)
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
        "straight_length_m": length,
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
            xy = waypoints_of(found, found.polyline, options, epsilon_m)
            real = real_cost(found)
            leg["detour"] = {
                **route_fields(detour_view, path, real, vmax, found.graph, found.points),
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
    ends_xy = view.cell_centres(line[:, 0], line[:, 1])
    features.insert(0, line_feature(view, ends_xy, {"role": "leg", **leg}))
    return leg, features
