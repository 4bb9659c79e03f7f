"""Snapping, as routing services do: an endpoint that cannot be routed from (in NO-GO, or
in a region the other endpoint cannot reach) moves to the nearest cell that can be, when
``RouteOptions.snap`` asks; the answer says where (``snapped_start`` /
``snapped_destination``). :func:`service.ops.paths.least_cost` calls :func:`snap_ends`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from service.errors import NoRoute
from service.ops.endpoints import Endpoints, centre_point, map_xy
from service.ops.options import RouteOptions

__all__ = ["NOT_SNAPPED", "Snapped", "cell_distances", "nearest_cell", "point_inside", "snap_ends"]


@dataclass(frozen=True)
class Snapped:
    """Where :func:`snap_ends` moved each endpoint: ``{"point", "distance_m", "cell"}``
    or ``None`` for one it left alone."""

    start: dict | None = None
    destination: dict | None = None

    def echo(self) -> dict:
        return {"snapped_start": self.start, "snapped_destination": self.destination}


NOT_SNAPPED = Snapped()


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
    start = _End(raster, labels, ends.start, ends.p, "start")
    dest = _End(raster, labels, ends.dest, ends.q, "destination")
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
    moved = Endpoints(start.cell, dest.cell, _centre_of(raster, start), _centre_of(raster, dest))
    return moved, Snapped(start.echo, dest.echo)


def _centre_of(raster, end: _End) -> tuple[float, float] | None:
    """The point an endpoint is routed from, in centre coordinates: the given point when
    it did not move (unchanged to the bit), else the snapped point inside its new cell."""
    if end.echo is None:
        return end.point
    return centre_point(raster, end.xy)


class _End:
    """One endpoint while it is being snapped."""

    def __init__(self, raster, labels, cell, point, what: str) -> None:
        self.raster, self.labels, self.what = raster, labels, what
        self.cell = (int(cell[0]), int(cell[1]))
        self.point = point  # centre coordinates, as given
        self.given = map_xy(raster, point)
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
