"""Resistance over one time step, along the straight line or the least-cost path.

With ``then`` (the way points after ``destination``) the step's time is spent leg by leg
(each leg least-cost or straight as ``path`` says): a unit that reaches a way point with
time left goes on toward the next. The answer is that of the last leg walked, with
distance, time, speed factor and resistance over the whole step, ``waypoints_passed``
and the first leg's start and destination cells. Walking the legs one after another is
walking their concatenated cell paths, so the multi-leg answer equals one walk along
them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from service.engine.cached_walk import walk_cached
from service.engine.resistance import TimeStep
from service.engine.router import SearchNeeded
from service.engine.slope_walk import slope_polyline_walk
from service.engine.walk import polyline_walk, segment_cells
from service.errors import EndpointNoGo, NoRoute, UnsupportedCombination
from service.ops.endpoints import (
    Endpoints,
    cell_echo,
    leg,
    locate,
    locate_all,
    view_around,
)
from service.ops.objective import require_layers, require_time
from service.ops.options import Limits, RouteOptions
from service.ops.paths import graph_of, least_cost
from service.ops.snapping import NOT_SNAPPED, snap_ends

__all__ = ["SearchNeeded", "resistance", "resistance_along", "walk_leg"]


def walk_leg(
    raster,
    ends: Endpoints,
    options: RouteOptions,
    limits: Limits,
    *,
    time_step_s,
    max_speed_mps,
    path,
    search=True,
):
    """``(view, ends in it, cells, TimeStep, Snapped)``: one time step along one leg.

    ``search=False`` walks only what needs no search and no disk read (a straight line,
    a cached route) and raises ``SearchNeeded`` otherwise: cheap enough for the event loop.
    With ``options.snap`` a least-cost leg's destination is snapped; its start never is
    (the unit is where it is: in NO-GO it stays, resistance 1).
    """
    if not search and raster.storage != "memory":
        raise SearchNeeded
    if path != "straight" and _reads_cached_trees(raster, options):
        hit = walk_cached(
            raster.router, ends.p, ends.q, options.corner_cutting, max_speed_mps, time_step_s
        )
        if hit is not None:  # what least_cost and polyline_walk below give, in one call
            route, step = hit
            return raster, ends.within(raster), route.cells, step, NOT_SNAPPED
    graph = graph_of(raster, options)
    view, local = view_around(raster, ends)
    snapped = NOT_SNAPPED
    if path == "straight":
        line = np.array([local.p, local.q])
        cells = segment_cells(local.p, local.q, view.shape)
    elif view.no_go[local.start]:
        if options.snap:  # the destination still leaves NO-GO, for the echo
            ends, snapped = snap_ends(raster, ends, options, fixed_start=True)
            view, local = view_around(raster, ends)
        line = np.array([local.p])  # stuck where it stands
        cells = np.array([local.start], dtype=np.int64)
    else:
        found = least_cost(raster, ends, options, limits, search=search, fixed_start=True)
        view, local, cells = found.view, found.local, found.cells
        graph, snapped = found.graph, found.snapped
        line = found.polyline  # every engine's path runs from the exact points
    if graph.elevation is not None:  # over the ground, 3-D
        step = slope_polyline_walk(
            line,
            view.grid,
            graph.elevation,
            view.sampling,
            max_speed_mps,
            time_step_s,
            options.corner_cutting,
            graph.neighbours,
        )
    else:
        step = polyline_walk(
            line, view.grid, view.sampling, max_speed_mps, time_step_s, options.corner_cutting
        )
    return view, local, cells, step, snapped


def _reads_cached_trees(raster, options: RouteOptions) -> bool:
    """Whether ``least_cost`` would ask the raster's router (whose cached trees
    :func:`walk_cached` reads): a raster in memory, the 8-neighbour planar graph, time
    alone. Snapping needs nothing here: a tree that answers was searched to this very
    destination from a region holding the start, so neither endpoint would move."""
    objective = options.objective
    return (
        raster.storage == "memory"
        and options.neighbours == 8
        and not options.slope_distance
        and (objective is None or objective.time_only)
    )


def resistance(
    raster,
    start,
    dest,
    options: RouteOptions,
    limits: Limits,
    *,
    time_step_s,
    max_speed_mps,
    path="least_cost",
    crs=None,
    search=True,
) -> dict:
    """The time-step walk along the straight line or the least-cost path (see
    :func:`walk_leg` for ``search``)."""
    check_objective(raster, options, path)
    ends = locate(raster, start, dest, crs)
    view, local, cells, step, snapped = walk_leg(
        raster,
        ends,
        options,
        limits,
        time_step_s=time_step_s,
        max_speed_mps=max_speed_mps,
        path=path,
        search=search,
    )
    return {**_answer(raster, view, local, cells, step, path, options), **snapped.echo()}


def resistance_along(
    raster,
    start,
    dest,
    options: RouteOptions,
    limits: Limits,
    *,
    time_step_s,
    max_speed_mps,
    then=(),
    path="least_cost",
    crs=None,
) -> dict:
    """The time-step walk from ``start`` through ``dest`` and the way points ``then``.

    Each leg starts where the last one ended (with ``options.snap``, each leg's end is
    snapped as a single leg's is); the snap echo is that of ``dest``.
    """
    check_objective(raster, options, path)
    ends = locate(raster, start, dest, crs)
    later = locate_all(raster, then, crs, "then")
    walk = {"max_speed_mps": max_speed_mps, "path": path}
    first = walk_leg(raster, ends, options, limits, time_step_s=time_step_s, **walk)
    view, local, cells, step, snapped = first
    distance, used, passed, path_cells = step.distance_m, step.time_s, 0, len(cells)
    while step.reached_destination:
        passed += 1
        if passed == len(later) + 1:
            break
        r, c = view.offset  # where the last leg ended, in the whole raster
        here = (view.global_cell(*local.dest), (local.q[0] + r, local.q[1] + c))
        try:  # with no time left, a leg of zero length is still passed
            view, local, cells, step, _ = walk_leg(
                raster,
                leg(here, later[passed - 1]),
                options,
                limits,
                time_step_s=max(time_step_s - used, 0.0),
                **walk,
            )
        except (EndpointNoGo, NoRoute) as exc:
            raise type(exc)(f"leg {passed + 1} (to then[{passed - 1}]): {exc.detail}") from None
        distance, used = distance + step.distance_m, used + step.time_s
        path_cells += len(cells)
    whole = _whole(first[3], step, distance, used, max_speed_mps)
    answer = _answer(raster, view, local, cells, whole, path, options)
    return {
        **answer,
        "reached_destination": passed == len(later) + 1,
        "waypoints_passed": passed,
        "waypoints_total": len(later) + 1,
        "path_cells": path_cells,
        "start_cell": cell_echo(first[0], first[1].start),
        "destination_cell": cell_echo(first[0], first[1].dest),
        **snapped.echo(),
    }


def check_objective(raster, options: RouteOptions, path: str) -> None:
    """An objective names layers the raster has and weighs a least-cost path (a straight
    one has no choice to weigh: ``UnsupportedCombination``)."""
    objective = options.objective
    if objective is None:
        return
    if path == "straight":
        raise UnsupportedCombination(
            "objective weighs the choice of a least-cost path; path 'straight' has none "
            "(leave objective out, or ask for path 'least_cost')"
        )
    require_layers(raster, objective)
    require_time(raster, objective)


def _answer(
    raster, view, local: Endpoints, cells, step: TimeStep, path, options: RouteOptions
) -> dict:
    """The resistance response for a time step walked along ``cells`` in ``view``."""
    pos = view.cell_centre(*step.position)
    blocked_at = None
    if step.blocked_cell is not None:
        blocked_at = cell_echo(view, step.blocked_cell)
    return {
        "raster": raster.name,
        "crs": raster.crs_name,
        "path": path,
        **options.echo(),
        "objective": options.objective_echo(),
        "resistance": step.resistance,
        "speed_factor": step.speed_factor,
        "mean_speed_mps": step.mean_speed_mps,
        "distance_m": step.distance_m,
        "time_s": step.time_s,
        "position": [pos[0], pos[1]],
        "reached_destination": step.reached_destination,
        "blocked": step.blocked,
        "blocked_at": blocked_at,
        "blocked_reason": step.blocked_reason,
        "path_cells": int(len(cells)),
        "start_cell": cell_echo(view, local.start),
        "destination_cell": cell_echo(view, local.dest),
        "waypoints_passed": int(step.reached_destination),
        "waypoints_total": 1,
    }


def _whole(first: TimeStep, last: TimeStep, distance, used, vmax) -> TimeStep:
    """The last leg's step with distance, time and speeds over the whole step."""
    if last is first:
        return first
    mean = distance / used if used > 0 else first.mean_speed_mps
    factor = min(max(mean / vmax, 0.0), 1.0)
    return replace(
        last,
        distance_m=distance,
        time_s=used,
        mean_speed_mps=mean,
        speed_factor=factor,
        resistance=1.0 - factor,
    )
