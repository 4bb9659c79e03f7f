"""The operations called with keyword options, as tests and benchmarks write them.

Each builds the one :class:`RouteOptions` and :class:`Limits` the operation takes from
plain keywords, so a test says ``route(r, a, b, neighbours=16)``.
"""

from __future__ import annotations

from service.ops import line as line_ops
from service.ops import pathcheck, reach, sight
from service.ops import resistance as resistance_ops
from service.ops import route as route_ops
from service.ops.endpoints import locate  # noqa: F401 - re-exported for the tests
from service.ops.options import (
    Alternatives,
    Exposure,
    Limits,
    Objective,
    Observer,
    RouteOptions,
)

__all__ = [
    "Limits",
    "Objective",
    "Observer",
    "RouteOptions",
    "concealed_route",
    "cost_distance_tiff",
    "isochrone",
    "line",
    "locate",
    "options",
    "path_check",
    "resistance",
    "resistance_along",
    "route",
    "viewshed",
    "viewshed_geotiff",
    "waypoints",
]

_OPTION_NAMES = ("corner_cutting", "neighbours", "slope_distance", "snap", "snap_max_m")
_ALTERNATIVE_NAMES = {
    "alternatives": "count",
    "max_stretch": "max_stretch",
    "max_shared": "max_shared",
    "corridor_cells": "corridor_cells",
}


def options(kw: dict, observers=None, exposure_weight=5.0) -> RouteOptions:
    """Pop the route options out of ``kw`` (``objective``: an :class:`Objective`; with
    ``observers``, the concealed route's objective, time 1 plus their exposure)."""
    plain = {k: kw.pop(k) for k in _OPTION_NAMES if k in kw}
    wanted = {v: kw.pop(k) for k, v in _ALTERNATIVE_NAMES.items() if k in kw}
    objective = kw.pop("objective", None)
    if observers is not None:
        exposure = Exposure(tuple(observers), exposure_weight)
        objective = Objective(1.0, exposure, crs=kw.get("crs"))
    return RouteOptions(**plain, alternatives=Alternatives(**wanted), objective=objective)


def _limits(kw: dict) -> Limits:
    return kw.pop("limits", None) or Limits()


def route(raster, start, dest, **kw):
    return route_ops.route(raster, start, dest, options(kw), _limits(kw), **kw)


def waypoints(raster, start, dest, epsilon_m=12.5, **kw):
    return route_ops.route(raster, start, dest, options(kw), _limits(kw), epsilon_m=epsilon_m, **kw)


def concealed_route(raster, start, dest, observers, exposure_weight=5.0, **kw):
    opts = options(kw, observers, exposure_weight)
    return route_ops.concealed_route(raster, start, dest, opts, _limits(kw), **kw)


def resistance(raster, start, dest, **kw):
    return resistance_ops.resistance(raster, start, dest, options(kw), _limits(kw), **kw)


def resistance_along(raster, start, dest, **kw):
    return resistance_ops.resistance_along(raster, start, dest, options(kw), _limits(kw), **kw)


def line(raster, start, dest, **kw):
    return line_ops.line(raster, start, dest, _limits(kw), **kw)


def path_check(raster, points, **kw):
    return pathcheck.path_check(raster, points, options(kw), _limits(kw), **kw)


def cost_distance_tiff(raster, sources, **kw):
    limits = (
        Limits(cost_distance_max_cells=kw.pop("max_cells")) if "max_cells" in kw else _limits(kw)
    )
    return reach.cost_distance_tiff(raster, sources, options(kw), limits, **kw)


def isochrone(raster, point, **kw):
    limits = (
        Limits(cost_distance_max_cells=kw.pop("max_cells")) if "max_cells" in kw else _limits(kw)
    )
    return reach.isochrone(raster, point, options(kw), limits, **kw)


def viewshed(raster, observers, crs=None, limits=None):
    return sight.viewshed(raster, observers, crs, limits or Limits())


def viewshed_geotiff(raster, observers, crs=None, limits=None):
    return sight.viewshed_geotiff(raster, observers, crs, limits or Limits())
