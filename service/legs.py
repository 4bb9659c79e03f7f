"""The whole remaining path in one time step: a resistance request with ``then``.

``destination`` stays the unit's next way point; ``then`` lists the way points after
it. The step's time is spent leg by leg (each leg least-cost or straight as ``path``
says): a unit that reaches a way point with time left goes on toward the next. The
answer is that of the last leg walked, with distance, time, speed factor and
resistance over the whole step, ``waypoints_passed`` and the first leg's start and
destination cells. Walking the legs one after another is walking their concatenated
cell paths, so the multi-leg answer equals one walk along them.
"""

from __future__ import annotations

from dataclasses import replace

from service.coords import normalise_crs, point_to_cell
from service.errors import EndpointNoGo, NoRoute
from service.queries import Endpoints, cell_echo, locate, step_answer, walk_leg


def resistance_along(raster, start, dest, *, time_step_s, max_speed_mps, then=(),
                     path="least_cost", crs=None, corner_cutting=False,
                     neighbours=8, slope_distance=False) -> dict:
    """The time-step walk from ``start`` through ``dest`` and the way points ``then``."""
    ends = locate(raster, start, dest, crs)
    crs = normalise_crs(crs)
    later = [point_to_cell(raster, p, crs, f"then[{i}]") for i, p in enumerate(then)]
    legs = [ends] + [Endpoints(a, b) for a, b in zip([ends.dest] + later[:-1], later)]
    options = {"max_speed_mps": max_speed_mps, "path": path, "corner_cutting": corner_cutting,
               "neighbours": neighbours, "slope_distance": slope_distance}
    first = walk_leg(raster, ends, time_step_s=time_step_s, **options)
    view, local, cells, step = first
    distance, used, passed, path_cells = step.distance_m, step.time_s, 0, len(cells)
    while step.reached_destination:
        passed += 1
        if passed == len(legs):
            break
        try:  # with no time left, a leg of zero length is still passed
            view, local, cells, step = walk_leg(raster, legs[passed],
                                                time_step_s=max(time_step_s - used, 0.0),
                                                **options)
        except (EndpointNoGo, NoRoute) as exc:
            raise type(exc)(f"leg {passed + 1} (to then[{passed - 1}]): {exc.detail}") from None
        distance, used = distance + step.distance_m, used + step.time_s
        path_cells += len(cells)
    answer = step_answer(raster, view, local, cells, _whole(first[3], step, distance, used,
                                                            max_speed_mps), path,
                         corner_cutting, neighbours, slope_distance)
    last = passed == len(legs)
    return {**answer, "reached_destination": last, "waypoints_passed": passed,
            "waypoints_total": len(legs), "path_cells": path_cells,
            "start_cell": cell_echo(first[0], first[1].start),
            "destination_cell": cell_echo(first[0], first[1].dest)}


def _whole(first, last, distance, used, vmax):
    """The last leg's step with distance, time and speeds over the whole step."""
    if last is first:
        return first
    mean = distance / used if used > 0 else first.mean_speed_mps
    factor = min(max(mean / vmax, 0.0), 1.0)
    return replace(last, distance_m=distance, time_s=used, mean_speed_mps=mean,
                   speed_factor=factor, resistance=1.0 - factor)
