"""The one place a least-cost path is sought: options in, the engine for them chosen.

:func:`least_cost` takes the request's :class:`~service.ops.options.RouteOptions` whole
and picks the search: the raster's router (landmarks, reuse cache) or window search for
the 8-neighbour planar graph, the plain engine search for 16 neighbours, slope-true
distance or a weighted (exposure) grid. Every route-like operation calls it, so every
option reaches every answer; a combination no engine offers is refused here with
``unsupported_combination``. With ``options.snap`` it first moves an endpoint that
cannot be used to the nearest one that can (:func:`snap_ends`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from service.engine.grid import Grid
from service.engine.paths import Graph, path_cost, shortest_path, step_lengths
from service.engine.router import SearchNeeded
from service.engine.viewshed import exposed_grid
from service.errors import NoRoute, RequestTooLarge, UnsupportedCombination
from service.ops.endpoints import Endpoints, cell_echo, require_passable, view_around
from service.ops.options import Limits, RouteOptions
from service.ops.visibility import Visibility, visibility
from service.raster.files import require_elevation
from service.raster.memory import CostRaster

__all__ = [
    "NOT_SNAPPED",
    "Found",
    "SearchNeeded",
    "Snapped",
    "graph_of",
    "least_cost",
    "path_xy",
    "real_cost",
    "route_fields",
    "snap_ends",
    "summary",
]


@dataclass(frozen=True)
class Snapped:
    """Where :func:`snap_ends` moved each endpoint: ``{"point", "distance_m", "cell"}``
    or ``None`` for one it left alone."""

    start: dict | None = None
    destination: dict | None = None

    def echo(self) -> dict:
        return {"snapped_start": self.start, "snapped_destination": self.destination}


NOT_SNAPPED = Snapped()


@dataclass(frozen=True, eq=False)
class Found:
    """A least-cost path in the cells of ``view``, with what it was sought on.

    ``cost`` is the searched cost: on ``grid``, which is the view's own unless the
    options weigh exposure (``seen``); ``graph`` the moves it may make.
    """

    view: CostRaster
    local: Endpoints
    cells: np.ndarray
    cost: float
    grid: Grid
    graph: Graph
    seen: Visibility | None = None
    snapped: Snapped = NOT_SNAPPED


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

    ``search=False`` answers only from the reuse cache (raises ``SearchNeeded``
    otherwise): cheap enough for the event loop. ``crs`` is that of the observers'
    points when ``options.exposure`` is set. With ``options.snap`` the endpoints are
    first snapped (:func:`snap_ends`; ``fixed_start`` keeps the start where it is).

    Raises ``EndpointNoGo``, ``NoRoute`` (at once when NO-GO separates the endpoints),
    ``NoElevation``, ``UnsupportedCombination``, ``SearchTooLarge``, and for a raster read
    window by window ``RequestTooLarge`` if the route needs more than its window limit.
    """
    lazy = raster.storage != "memory"
    plain = options.neighbours == 8 and not options.slope_distance and options.exposure is None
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
            ends.start,
            ends.dest,
            options.corner_cutting,
            search=search,
            budget=limits.max_search_cells,
        )
        local = ends.within(view)
        return Found(view, local, route.cells, route.cost, view.grid, graph, snapped=snapped)
    # A memory raster from here on. Knight's moves only join cells that are 4-connected
    # through passable ones, so the 8-neighbour regions hold for 16 neighbours too.
    _require_connected(raster, ends, options.corner_cutting)
    grid, seen = raster.grid, None
    if options.exposure is not None:
        seen = visibility(raster, options.exposure.observers, crs, limits)
        codes, lut = exposed_grid(raster.codes, raster.lut, seen.visible, options.exposure.weight)
        grid = Grid(codes, lut)
    found = shortest_path(grid, ends.start, ends.dest, raster.sampling, graph)
    return Found(raster, ends, found.cells, found.cost, grid, graph, seen, snapped)


def _require_connected(raster, ends: Endpoints, corner_cutting: bool) -> None:
    labels = raster.components(corner_cutting)
    if labels[ends.start] != labels[ends.dest]:
        raise NoRoute(
            f"no route in raster {raster.name!r}: start and destination lie in regions "
            "separated by NO-GO cells"
            + ("" if corner_cutting else " (diagonal gaps between NO-GO cells are closed)")
        )


def real_cost(found: Found) -> float:
    """The path's cost on the real raster (the searched one unless exposure weighed it)."""
    if found.grid is found.view.grid:
        return found.cost
    return path_cost(found.cells, found.view.grid, found.view.sampling, found.graph)


def path_xy(view, cells: np.ndarray, limits: Limits) -> np.ndarray:
    """Map coordinates of the path's cell centres (``RequestTooLarge`` past the limit)."""
    if len(cells) > limits.max_path_cells:
        raise RequestTooLarge(
            f"the path has {len(cells)} cells, more than the limit of {limits.max_path_cells}"
            " a response may list; ask for way points instead"
        )
    return view.cell_centres(cells[:, 0], cells[:, 1])


def route_fields(
    view, cells: np.ndarray, cost: float, max_speed_mps: float | None, graph: Graph
) -> dict:
    """Cost, travel time, length, mean resistance and cell count of a cell path."""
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
        **route_fields(view, found.cells, real_cost(found), max_speed_mps, found.graph),
        "start_cell": cell_echo(view, found.local.start),
        "destination_cell": cell_echo(view, found.local.dest),
        **found.snapped.echo(),
    }


# -- snapping ----------------------------------------------------------------------------


def snap_ends(
    raster, ends: Endpoints, options: RouteOptions, *, fixed_start: bool = False
) -> tuple[Endpoints, Snapped]:
    """The endpoints a search should use, and the echo of any it moved.

    Without ``options.snap`` the endpoints are returned as they are. With it, an endpoint
    is moved when it lies in a NO-GO cell or in a region (``raster.components``) the
    other endpoint cannot reach, to the nearest cell of the region it must join:

    * one endpoint in NO-GO: it moves into the other's region;
    * both passable, different regions: the one in the smaller region moves into the
      other's (the destination on a tie);
    * both in NO-GO: each goes to its nearest passable cell, then as above;
    * ``fixed_start`` (a unit that is where it is): only the destination moves, into the
      start's region (a start in NO-GO stays, and the destination only leaves NO-GO).

    *Nearest* is by Euclidean distance from the given point to the nearest point of the
    cell; the point used is that nearest point, pulled 1 mm inside the cell's edges.
    A raster read window by window has no regions: there an endpoint only leaves NO-GO.
    Raises ``NoRoute`` when the cell needed is farther than ``options.snap_max_m``
    (default: three of the raster's larger cell size), naming both distances.
    """
    if not options.snap:
        return ends, NOT_SNAPPED
    limit = options.snap_max_m
    if limit is None:
        limit = 3.0 * max(raster.res_x, raster.res_y)
    labels = raster.components(options.corner_cutting) if raster.storage == "memory" else None
    start = _End(raster, labels, ends.start, ends.start_xy, "start")
    dest = _End(raster, labels, ends.dest, ends.dest_xy, "destination")
    if fixed_start:
        dest.move(start.label or None, limit, "start")
    elif start.label == 0 and dest.label == 0:
        start.move(None, limit, None)
        dest.move(None, limit, None)
    elif start.label == 0:
        start.move(dest.label, limit, "destination")
    elif dest.label == 0:
        dest.move(start.label, limit, "start")
    if labels is not None and start.label and dest.label and start.label != dest.label:
        sizes = np.bincount(labels.ravel())
        if sizes[start.label] < sizes[dest.label] and not fixed_start:
            start.move(dest.label, limit, "destination")
        else:
            dest.move(start.label, limit, "start")
    moved = Endpoints(start.cell, dest.cell, start.xy, dest.xy)
    return moved, Snapped(start.echo, dest.echo)


class _End:
    """One endpoint while it is being snapped."""

    def __init__(self, raster, labels, cell, xy, what: str) -> None:
        self.raster, self.labels, self.what = raster, labels, what
        self.cell = (int(cell[0]), int(cell[1]))
        self.given = tuple(xy) if xy is not None else raster.cell_centre(*cell)
        self.xy = self.given
        self.label = self._label(self.cell)
        self.echo: dict | None = None

    def _label(self, cell) -> int:
        if self.labels is not None:
            return int(self.labels[cell])
        r, c = cell
        return int(not self.raster.piece((r, r + 1, c, c + 1)).no_go[0, 0])

    def move(self, region: int | None, limit: float, toward: str | None) -> None:
        """Into ``region`` (``None``: any passable cell), unless it is there already."""
        if (region is None and self.label != 0) or (region is not None and self.label == region):
            return
        cell, distance = nearest_cell(self.raster, self.labels, self.given, region, limit)
        if cell is None:
            aim = "passable cell" if toward is None else f"cell reachable from the {toward}"
            found = (
                f"the nearest is {distance:.2f} m away"
                if math.isfinite(distance)
                else "there is none within reach"
            )
            x, y = self.given
            raise NoRoute(
                f"no route in raster {self.raster.name!r}: {self.what} [{x:.2f}, {y:.2f}] "
                f"cannot be snapped: {found}, no {aim} within snap_max_m {limit:g} m"
            )
        self.cell = cell
        self.xy = point_inside(self.raster, cell, self.given)
        self.label = self._label(cell)
        row, col = self.raster.global_cell(*cell)
        self.echo = {
            "point": [self.xy[0], self.xy[1]],
            "distance_m": math.hypot(self.xy[0] - self.given[0], self.xy[1] - self.given[1]),
            "col": col,
            "row": row,
        }


#: How far inside its cell a snapped point lies (map units), as stopped units stand.
INSIDE_M = 0.001


def _cell_edges(raster, rows: np.ndarray, cols: np.ndarray):
    """``(xmin, xmax)`` per column and ``(ymin, ymax)`` per row of a north-up raster."""
    t = raster.transform
    x0, x1 = t.c + cols * t.a, t.c + (cols + 1) * t.a
    y0, y1 = t.f + rows * t.e, t.f + (rows + 1) * t.e
    return np.minimum(x0, x1), np.maximum(x0, x1), np.minimum(y0, y1), np.maximum(y0, y1)


def point_inside(raster, cell: tuple[int, int], xy) -> tuple[float, float]:
    """The point of ``cell`` nearest ``xy``, at least 1 mm (or a quarter cell) inside."""
    xmin, xmax, ymin, ymax = _cell_edges(raster, np.array([cell[0]]), np.array([cell[1]]))
    ex, ey = min(INSIDE_M, raster.res_x / 4), min(INSIDE_M, raster.res_y / 4)
    x = min(max(float(xy[0]), float(xmin[0]) + ex), float(xmax[0]) - ex)
    y = min(max(float(xy[1]), float(ymin[0]) + ey), float(ymax[0]) - ey)
    return x, y


def cell_distances(raster, rows: np.ndarray, cols: np.ndarray, xy) -> np.ndarray:
    """Euclidean distance from ``xy`` to the nearest point of each cell ``(rows, cols)``."""
    xmin, xmax, ymin, ymax = _cell_edges(raster, rows, cols)
    dx = np.maximum(np.maximum(xmin - xy[0], xy[0] - xmax), 0.0)
    dy = np.maximum(np.maximum(ymin - xy[1], xy[1] - ymax), 0.0)
    return np.hypot(dx, dy)


def nearest_cell(
    raster, labels, xy, region: int | None, limit: float
) -> tuple[tuple[int, int] | None, float]:
    """``(cell, distance)`` of the cell of ``region`` (``None``: any passable) nearest
    ``xy`` within ``limit`` metres; ``(None, distance of the nearest one)`` if it is
    farther (``inf`` if none, or none within the window of a lazily read raster).

    Ties go to the cell whose centre is nearer, then to the lower row and column.
    """
    rows, cols = raster.shape
    col_f, row_f = raster.fractional_cell(float(xy[0]), float(xy[1]))
    row, col = math.floor(row_f), math.floor(col_f)
    small = min(raster.res_x, raster.res_y)
    widest = max(math.ceil(limit / raster.res_y), math.ceil(limit / raster.res_x)) + 1
    k = 2
    while True:  # growing windows: a cell outside k rings is at least k cells away
        k = min(k, widest)
        window = (max(row - k, 0), min(row + k + 1, rows), max(col - k, 0), min(col + k + 1, cols))
        cell, distance = _closest(raster, _candidates(raster, labels, region, window), window, xy)
        if k == widest or (cell is not None and distance < k * small):
            break
        k *= 2
    if cell is not None and distance <= limit:
        return cell, distance
    if labels is not None:  # the distance of the nearest one anywhere, for the error
        _, distance = _closest(raster, _candidates(raster, labels, region, None), None, xy)
    return None, distance


def _candidates(raster, labels, region, window) -> np.ndarray:
    rows, cols = raster.shape
    r0, r1, c0, c1 = window if window is not None else (0, rows, 0, cols)
    if labels is None:
        return ~raster.piece((r0, r1, c0, c1)).no_go
    part = labels[r0:r1, c0:c1]
    return part > 0 if region is None else part == region


def _closest(raster, mask: np.ndarray, window, xy) -> tuple[tuple[int, int] | None, float]:
    rr, cc = np.nonzero(mask)
    if len(rr) == 0:
        return None, math.inf
    if window is not None:
        rr, cc = rr + window[0], cc + window[2]
    d = cell_distances(raster, rr, cc, xy)
    centres = raster.cell_centres(rr, cc)
    to_centre = np.hypot(centres[:, 0] - xy[0], centres[:, 1] - xy[1])
    best = np.lexsort((cc, rr, to_centre, d))[0]
    return (int(rr[best]), int(cc[best])), float(d[best])
