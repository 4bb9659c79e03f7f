"""A route over the cost raster: the full path, way points, start, destination, scale bar."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from service.engine.paths import step_lengths
from service.engine.segments import polyline_length
from service.engine.waypoints import safe_waypoints_exact
from service.ops.endpoints import locate
from service.ops.options import Limits, RouteOptions
from service.ops.paths import least_cost, real_cost
from service.raster.memory import CostRaster
from service.render import draw
from service.render.frame import Bbox, Frame, fit_frame
from service.render.picture import Picture, encode, terrain

#: Longer side of a route picture (pixels).
ROUTE_LONG_SIDE_PX = 1024
#: Margin around the route: this share of its longer extent, and at least this many cells.
MARGIN_SHARE = 0.08
MARGIN_CELLS = 25
#: A route picture is never more elongated than this (its short side is widened).
MAX_ASPECT = 2.0


def route_bbox(raster: CostRaster, xy: np.ndarray) -> Bbox:
    """The path's bbox plus a margin, no flatter than ``MAX_ASPECT``, clipped to the raster."""
    half_x, half_y = raster.res_x / 2, raster.res_y / 2
    minx, miny = xy.min(axis=0) - (half_x, half_y)
    maxx, maxy = xy.max(axis=0) + (half_x, half_y)
    margin = max(
        MARGIN_SHARE * max(maxx - minx, maxy - miny), MARGIN_CELLS * max(raster.res_x, raster.res_y)
    )
    minx, miny, maxx, maxy = minx - margin, miny - margin, maxx + margin, maxy + margin
    span_x, span_y = maxx - minx, maxy - miny
    if span_x < span_y / MAX_ASPECT:
        grow = (span_y / MAX_ASPECT - span_x) / 2
        minx, maxx = minx - grow, maxx + grow
    elif span_y < span_x / MAX_ASPECT:
        grow = (span_x / MAX_ASPECT - span_y) / 2
        miny, maxy = miny - grow, maxy + grow
    bminx, bminy, bmaxx, bmaxy = raster.bounds
    return (max(minx, bminx), max(miny, bminy), min(maxx, bmaxx), min(maxy, bmaxy))


def _caption(raster, length_m, cost_m, max_speed_mps, waypoint_count, epsilon_m) -> list[str]:
    lines = [
        f"{raster.name}: least-cost route {length_m / 1000:.2f} km, "
        f"cost {cost_m / 1000:.2f} km GO-equivalent"
    ]
    if max_speed_mps is not None:
        lines.append(
            f"travel time {draw.format_duration(cost_m / max_speed_mps)} at {max_speed_mps:g} m/s"
        )
    if waypoint_count is not None:
        lines.append(f"{waypoint_count} way points (tolerance {epsilon_m:g} m)")
    return lines


def route_png(
    raster: CostRaster,
    start,
    dest,
    options: RouteOptions,
    limits: Limits,
    *,
    crs=None,
    max_speed_mps=None,
    epsilon_m=None,
) -> Picture:
    """The least-cost route over the raster, cropped to it; way points if ``epsilon_m``.

    Raises the same errors as the JSON route (``PointOutsideRaster``, ``EndpointNoGo``,
    ``NoRoute``, ``InvalidInput``, ``UnsupportedCombination``).
    """
    found = least_cost(raster, locate(raster, start, dest, crs), options, limits, crs=crs)
    # The route's polyline from the exact start to the exact destination, as the JSON
    # route and way points give it.
    line, cost = found.polyline, real_cost(found)
    whole = line + np.asarray(found.view.offset, dtype=np.float64)
    xy = raster.cell_centres(whole[:, 0], whole[:, 1])
    waypoints = None
    if epsilon_m is not None:
        grid = found.view.grid
        keep = safe_waypoints_exact(
            line, xy, epsilon_m, grid.codes, grid.lut, options.corner_cutting
        )
        waypoints = xy[keep]
    frame = fit_frame(route_bbox(raster, xy), None, ROUTE_LONG_SIDE_PX)
    base = terrain(raster, frame)
    overlay = Image.new("RGBA", base.size, (0, 0, 0, 0))
    _draw_route(overlay, frame, xy, waypoints)
    length = float(step_lengths(found.cells, found.view.sampling, found.graph).sum())
    if found.points is not None and found.graph.elevation is None:
        length = polyline_length(found.points, found.view.sampling)
    draw.caption(
        overlay,
        _caption(
            raster,
            length,
            cost,
            max_speed_mps,
            None if waypoints is None else len(waypoints),
            epsilon_m,
        ),
    )
    draw.scale_bar(overlay, frame.metres_per_px)
    draw.legend(overlay, draw.route_entries(waypoints is not None) + draw.terrain_entries())
    return encode(Image.alpha_composite(base, overlay), frame, raster)


def _draw_route(image: Image.Image, frame: Frame, xy: np.ndarray, waypoints) -> None:
    canvas = ImageDraw.Draw(image)
    px = [tuple(p) for p in frame.to_pixels(xy).tolist()]
    if len(px) > 1:
        canvas.line(px, fill=(255, 255, 255), width=7, joint="curve")
        canvas.line(px, fill=draw.ROUTE_RGB, width=3, joint="curve")
    if waypoints is not None:
        for x, y in frame.to_pixels(waypoints)[1:-1].tolist():
            draw.waypoint_marker(canvas, x, y, 5)
    (sx, sy), (dx, dy) = px[0], px[-1]
    draw.destination_marker(canvas, dx, dy, 7)
    draw.start_marker(canvas, sx, sy, 8)
