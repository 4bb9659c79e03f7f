"""What each endpoint computes, without HTTP: raster + plain arguments -> plain dicts.

The API layer validates requests, calls one function here and returns its dict.

Each query runs on a *view*: the raster itself when it is held in memory, or, for a
raster read window by window (:mod:`service.lazy`), the window piece it needs. Views
carry an ``offset``; cells reported to the caller are always whole-raster cells.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from service.coords import map_to_lonlat, normalise_crs, point_to_cell
from service.engine.knight import find_path16
from service.engine.line import straight_line_cells
from service.engine.resistance import time_step_walk
from service.engine.route import find_path, path_length
from service.engine.slope import find_path_3d, step_lengths
from service.engine.waypoints import safe_waypoints
from service.errors import EndpointNoGo, InvalidInput, NoRoute, RequestTooLarge
from service.rasters import CostRaster, require_elevation
from service.routing import SearchNeeded

Point = Sequence[float]

#: Longest path (cells) a response may list; set from Settings at start-up.
MAX_PATH_CELLS = 5_000_000


@dataclass(frozen=True)
class Endpoints:
    start: tuple[int, int]
    dest: tuple[int, int]

    def within(self, view) -> Endpoints:
        """The same cells in the coordinates of a window ``view``."""
        r, c = view.offset
        return Endpoints((self.start[0] - r, self.start[1] - c),
                         (self.dest[0] - r, self.dest[1] - c))


def _lazy(raster) -> bool:
    return raster.storage == "lazy"


def _view_around(raster, ends: Endpoints):
    """``(view, ends in it)``: the raster, or the window holding both endpoints."""
    if not _lazy(raster):
        return raster, ends
    view = raster.piece_around(ends.start, ends.dest)
    return view, ends.within(view)


def locate(raster: CostRaster, start: Point, dest: Point, crs: str | None) -> Endpoints:
    """Cells of both request points (raises ``PointOutsideRaster``, ``InvalidInput``)."""
    crs = normalise_crs(crs)
    return Endpoints(
        point_to_cell(raster, start, crs, "start"),
        point_to_cell(raster, dest, crs, "destination"),
    )


def cell_echo(raster: CostRaster, cell: tuple[int, int]) -> dict:
    """Where a request point landed: the cell and its centre in map coordinates.

    ``cell`` is a cell of ``raster`` (a view); the echo gives whole-raster col and row.
    """
    row, col = int(cell[0]), int(cell[1])
    x, y = raster.cell_centre(row, col)
    whole_row, whole_col = raster.global_cell(row, col)
    return {"col": whole_col, "row": whole_row, "x": x, "y": y,
            "resistance": raster.resistance_of(row, col)}


def _require_passable(raster: CostRaster, cell: tuple[int, int], what: str) -> None:
    if raster.no_go[cell]:
        x, y = raster.cell_centre(*cell)
        row, col = raster.global_cell(*cell)
        raise EndpointNoGo(
            f"{what} lies in NO-GO cell [col {col}, row {row}] (centre [{x:.2f}, {y:.2f}]) "
            f"of raster {raster.name!r}: value {int(raster.values[cell])} with max_cost "
            f"{raster.max_cost}; move it onto passable ground"
        )


def least_cost_cells(raster: CostRaster, ends: Endpoints, corner_cutting: bool,
                     neighbours: int = 8):
    """The least-cost path between passable endpoints, refusing unreachable ones at once."""
    view, cells, cost = least_cost_view(raster, ends, corner_cutting, neighbours=neighbours)
    return cells + view.offset, cost


def least_cost_view(raster, ends: Endpoints, corner_cutting: bool, search: bool = True,
                    neighbours: int = 8, *, slope_distance: bool = False, grid=None):
    """``(view, cells, cost)``: the least-cost path in the cells of the view it lies in.

    ``neighbours``: 8, or 16 with knight's moves; ``slope_distance``: 3-D step lengths
    (needs elevation); ``grid``: search these slownesses instead of the raster's (same
    NO-GO cells; a memory raster only).

    Raises ``EndpointNoGo``, ``NoRoute``, ``NoElevation``, ``InvalidInput`` (16 neighbours
    with slope distance, or on a lazily read raster), for a lazily read raster
    ``RequestTooLarge`` if the route needs more than its search window limit;
    ``SearchNeeded`` if ``search`` is false and the reuse cache cannot answer.
    """
    special = neighbours == 16 or slope_distance or grid is not None
    if not search and (_lazy(raster) or special):
        raise SearchNeeded
    if slope_distance:
        require_elevation(raster, "slope_distance")
        if neighbours == 16:
            raise InvalidInput("slope_distance is offered with neighbours 8 only")
    view, local = _view_around(raster, ends)
    _require_passable(view, local.start, "start")
    _require_passable(view, local.dest, "destination")
    if neighbours == 16 and _lazy(raster):
        raise InvalidInput(f"neighbours 16 is not offered on raster {raster.name!r}, which is "
                           "read window by window; use neighbours 8")
    if _lazy(raster):
        piece, found = raster.least_cost(ends.start, ends.dest, corner_cutting)
        return piece, found.cells, found.cost
    labels = raster.components(corner_cutting)
    if labels[ends.start] != labels[ends.dest]:
        raise NoRoute(
            f"no route in raster {raster.name!r}: start and destination lie in regions "
            "separated by NO-GO cells"
            + ("" if corner_cutting else " (diagonal gaps between NO-GO cells are closed)")
        )
    if neighbours == 16:
        # Knight's moves only join cells that are 4-connected through passable ones, so
        # the 8-neighbour regions above hold for the 16-neighbour graph too.
        found = find_path16(grid or raster.grid, ends.start, ends.dest, raster.sampling,
                            corner_cutting)
    elif slope_distance:
        found = find_path_3d(grid or raster.grid, raster.elevation, ends.start, ends.dest,
                             raster.sampling, corner_cutting)
    elif grid is not None:
        found = find_path(grid, ends.start, ends.dest, raster.sampling, corner_cutting)
    else:
        found = raster.router.path(ends.start, ends.dest, corner_cutting, search)
    return raster, found.cells, found.cost


def path_lengths(raster, cells: np.ndarray, slope_distance: bool) -> np.ndarray:
    """Each step's length: planar, or 3-D over the raster's elevation."""
    return step_lengths(cells, raster.sampling, raster.elevation if slope_distance else None)


def _path_xy(raster: CostRaster, cells: np.ndarray) -> np.ndarray:
    if len(cells) > MAX_PATH_CELLS:
        raise RequestTooLarge(
            f"the path has {len(cells)} cells, more than the limit of {MAX_PATH_CELLS} "
            "a response may list; ask for way points instead"
        )
    return raster.cell_centres(cells[:, 0], cells[:, 1])


def route_fields(raster, cells, cost, max_speed_mps, slope_distance=False) -> dict:
    """Cost, travel time, length, mean resistance and cell count of a cell path."""
    length = float(path_lengths(raster, cells, slope_distance).sum())
    if cost > 0:
        mean_resistance = 1.0 - length / cost
    else:
        mean_resistance = float(raster.resistance_at(cells[:1, 0], cells[:1, 1])[0])
    return {
        "cost_m": cost,
        "travel_time_s": None if max_speed_mps is None else cost / max_speed_mps,
        "length_m": length,
        "mean_resistance": mean_resistance,
        "cell_count": int(len(cells)),
    }


def _summary(raster, ends, cells, cost, max_speed_mps, corner_cutting, neighbours=8,
             slope_distance=False) -> dict:
    return {
        "raster": raster.name,
        "crs": raster.crs_name,
        "corner_cutting": corner_cutting,
        "neighbours": neighbours,
        "slope_distance": slope_distance,
        **route_fields(raster, cells, cost, max_speed_mps, slope_distance),
        "start_cell": cell_echo(raster, ends.start),
        "destination_cell": cell_echo(raster, ends.dest),
    }


def route(raster, start, dest, *, crs=None, max_speed_mps=None, corner_cutting=False,
          geojson=False, neighbours=8, slope_distance=False) -> dict:
    """The least-cost route: summary plus the cell-centre path (or a GeoJSON Feature)."""
    ends = locate(raster, start, dest, crs)
    view, cells, cost = least_cost_view(raster, ends, corner_cutting, neighbours=neighbours,
                                        slope_distance=slope_distance)
    summary = _summary(view, ends.within(view), cells, cost, max_speed_mps, corner_cutting,
                       neighbours, slope_distance)
    xy = _path_xy(view, cells)
    if geojson:
        return _feature(view, xy, summary)
    return {**summary, "path": xy.tolist()}


def waypoints(raster, start, dest, *, crs=None, epsilon_m=12.5, max_speed_mps=None,
              corner_cutting=False, geojson=False, neighbours=8, slope_distance=False) -> dict:
    """Way points of the least-cost route (start and destination kept) and its summary."""
    ends = locate(raster, start, dest, crs)
    view, cells, cost = least_cost_view(raster, ends, corner_cutting, neighbours=neighbours,
                                        slope_distance=slope_distance)
    summary = _summary(view, ends.within(view), cells, cost, max_speed_mps, corner_cutting,
                       neighbours, slope_distance)
    xy = view.cell_centres(cells[:, 0], cells[:, 1])
    keep = safe_waypoints(cells, xy, epsilon_m, view.no_go, corner_cutting)
    summary = {**summary, "epsilon_m": epsilon_m}
    if geojson:
        return _feature(view, xy[keep], summary)
    return {**summary, "waypoints": xy[keep].tolist()}


def walk_leg(raster, ends: Endpoints, *, time_step_s, max_speed_mps, path, corner_cutting,
             search=True, neighbours=8, slope_distance=False):
    """``(view, ends in it, cells, TimeStep)``: one time step along one leg.

    ``search=False`` walks only what needs no search and no disk read (a straight line,
    a cached route) and raises ``SearchNeeded`` otherwise: cheap enough for the event loop.
    """
    if not search and _lazy(raster):
        raise SearchNeeded
    if slope_distance:
        require_elevation(raster, "slope_distance")
    view, local = _view_around(raster, ends)
    if path == "straight":
        cells = straight_line_cells(local.start, local.dest)
    elif view.no_go[local.start]:
        cells = np.array([local.start], dtype=np.int64)  # stuck where it stands
    else:
        view, cells, _ = least_cost_view(raster, ends, corner_cutting, search, neighbours,
                                         slope_distance=slope_distance)
        local = ends.within(view)
    step = time_step_walk(cells, view.grid, view.sampling, max_speed_mps,
                          time_step_s, corner_cutting,
                          elevation=view.elevation if slope_distance else None)
    return view, local, cells, step


def resistance(raster, start, dest, *, time_step_s, max_speed_mps, path="least_cost",
               crs=None, corner_cutting=False, search=True, neighbours=8,
               slope_distance=False) -> dict:
    """The time-step walk along the straight line or the least-cost path (see
    :func:`walk_leg` for ``search``)."""
    ends = locate(raster, start, dest, crs)
    view, local, cells, step = walk_leg(raster, ends, time_step_s=time_step_s,
                                        max_speed_mps=max_speed_mps, path=path,
                                        corner_cutting=corner_cutting, search=search,
                                        neighbours=neighbours, slope_distance=slope_distance)
    return step_answer(raster, view, local, cells, step, path, corner_cutting, neighbours,
                       slope_distance)


def step_answer(raster, view, local: Endpoints, cells, step, path, corner_cutting,
                neighbours=8, slope_distance=False) -> dict:
    """The resistance response for a time step walked along ``cells`` in ``view``."""
    pos = view.cell_centre(*step.position)
    blocked_at = None
    if step.blocked_cell is not None:
        blocked_at = cell_echo(view, step.blocked_cell)
    return {
        "raster": raster.name,
        "crs": raster.crs_name,
        "path": path,
        "corner_cutting": corner_cutting,
        "neighbours": neighbours,
        "slope_distance": slope_distance,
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
    }


def line(raster, start, dest, *, crs=None) -> dict:
    """The straight line's cells, their resistance, and where it first meets NO-GO."""
    ends = locate(raster, start, dest, crs)
    cells = straight_line_cells(ends.start, ends.dest)
    if len(cells) > MAX_PATH_CELLS:
        raise RequestTooLarge(f"the line has {len(cells)} cells, more than {MAX_PATH_CELLS}")
    view, local = _view_around(raster, ends)
    cells = cells - view.offset
    r = view.resistance_at(cells[:, 0], cells[:, 1])
    no_go = view.no_go[cells[:, 0], cells[:, 1]]
    first = int(np.argmax(no_go)) if no_go.any() else None
    return {
        "raster": raster.name,
        "crs": raster.crs_name,
        "cells": (cells + view.offset)[:, ::-1].tolist(),
        "resistance": r.tolist(),
        "length_m": path_length(cells, view.sampling),
        "cell_count": int(len(cells)),
        "passable": first is None,
        "first_no_go": None if first is None else cell_echo(view, tuple(cells[first])),
        "start_cell": cell_echo(view, local.start),
        "destination_cell": cell_echo(view, local.dest),
    }


def _feature(raster: CostRaster, xy: np.ndarray, properties: dict) -> dict:
    lonlat = map_to_lonlat(raster, xy)
    coords = lonlat.tolist() if len(lonlat) > 1 else lonlat.tolist() * 2
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": properties,
    }


__all__ = ["route", "waypoints", "resistance", "line", "locate", "NoRoute", "SearchNeeded"]
