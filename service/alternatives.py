"""Route and way points with ``alternatives: k``: the optimum plus up to k - 1 others.

The main fields of the answer are those of the least-cost route, exactly as without
alternatives; ``alternatives`` lists every route found (the optimum first), each costed
on the real raster (:mod:`service.engine.alternatives`). On a raster read window by
window, alternatives are sought inside the window that proved the optimum.
"""

from __future__ import annotations

from service.engine.alternatives import alternative_paths
from service.engine.waypoints import safe_waypoints
from service.queries import _feature, _path_xy, _summary, least_cost_view, locate, route_fields


def route_alternatives(raster, start, dest, *, alternatives, max_stretch=1.3,
                       max_shared=0.5, corridor_cells=3, crs=None, max_speed_mps=None,
                       corner_cutting=False, geojson=False, epsilon_m=None) -> dict:
    """The route (or, with ``epsilon_m``, way points) and up to ``alternatives`` routes."""
    ends = locate(raster, start, dest, crs)
    view, cells, cost = least_cost_view(raster, ends, corner_cutting)
    local = ends.within(view)
    found = alternative_paths(view.grid, local.start, local.dest, view.sampling,
                              corner_cutting, alternatives, max_stretch=max_stretch,
                              max_shared=max_shared, corridor_cells=corridor_cells,
                              optimum=(cells, cost))
    summary = _summary(view, local, cells, cost, max_speed_mps, corner_cutting)
    options = {"alternatives_requested": alternatives, "max_stretch": max_stretch,
               "max_shared": max_shared, "corridor_cells": corridor_cells,
               "alternatives_note": found.note, "searches": found.searches}
    if epsilon_m is not None:
        options["epsilon_m"] = epsilon_m
    routes = [_one(view, r, max_speed_mps, corner_cutting, epsilon_m) for r in found.routes]
    key = "path" if epsilon_m is None else "waypoints"
    if geojson:
        features = []
        for rank, (xy, fields) in enumerate(routes):
            feature = _feature(view, xy, {"rank": rank, **fields})
            features.append(feature)
        return {"type": "FeatureCollection", "features": features,
                "properties": {**summary, **options}}
    listed = [{**fields, key: xy.tolist()} for xy, fields in routes]
    return {**summary, **options, key: listed[0][key], "alternatives": listed}


def _one(view, route, max_speed_mps, corner_cutting, epsilon_m):
    """``(xy of the path or its way points, the route's fields)``."""
    cells = route.cells
    fields = {**route_fields(view, cells, route.cost, max_speed_mps),
              "shared_share": route.shared_share}
    xy = _path_xy(view, cells)
    if epsilon_m is not None:
        xy = xy[safe_waypoints(cells, xy, epsilon_m, view.no_go, corner_cutting)]
    return xy, fields
