"""Request points -> the cells they lie in, and how those cells are echoed to the caller.

Each query runs on a *view*: the raster itself when it is held in memory, or, for a
raster read window by window, the window piece it needs. Views carry an ``offset``;
cells reported to the caller are always whole-raster cells.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from service.errors import EndpointNoGo
from service.raster.coords import normalise_crs, point_position

Point = Sequence[float]


@dataclass(frozen=True)
class Endpoints:
    """The start and destination cells ``(row, col)`` of a request, and the points
    themselves in centre coordinates ``(row, col)`` (floats: the centre of cell
    ``(r, c)`` is ``(r, c)``; see :mod:`service.engine.segments`). Points left out are
    the cells' centres."""

    start: tuple[int, int]
    dest: tuple[int, int]
    start_point: tuple[float, float] | None = None
    dest_point: tuple[float, float] | None = None

    @property
    def p(self) -> tuple[float, float]:
        """The start point (centre coordinates)."""
        s = self.start_point
        return (float(self.start[0]), float(self.start[1])) if s is None else s

    @property
    def q(self) -> tuple[float, float]:
        """The destination point (centre coordinates)."""
        d = self.dest_point
        return (float(self.dest[0]), float(self.dest[1])) if d is None else d

    def within(self, view) -> Endpoints:
        """The same cells and points in the coordinates of a window ``view``."""
        r, c = view.offset
        if r == 0 and c == 0:  # a raster held whole: the same cells (and they are frozen)
            return self
        p, q = self.p, self.q
        return Endpoints(
            (self.start[0] - r, self.start[1] - c),
            (self.dest[0] - r, self.dest[1] - c),
            (p[0] - r, p[1] - c),
            (q[0] - r, q[1] - c),
        )


def map_xy(view, point: tuple[float, float]) -> tuple[float, float]:
    """A point in centre coordinates of ``view`` as map coordinates of its CRS."""
    return view.cell_centre(point[0], point[1])


def centre_point(view, xy: tuple[float, float]) -> tuple[float, float]:
    """A map point as centre coordinates ``(row, col)`` of ``view`` (the inverse)."""
    col_f, row_f = view.fractional_cell(xy[0], xy[1])
    return (float(row_f - 0.5), float(col_f - 0.5))


def locate(raster, start: Point, dest: Point, crs: str | None) -> Endpoints:
    """Cells and points of both request points (raises ``PointOutsideRaster``,
    ``InvalidInput``)."""
    crs = normalise_crs(crs)
    a, p = point_position(raster, start, crs, "start")
    b, q = point_position(raster, dest, crs, "destination")
    return Endpoints(a, b, p, q)


def locate_all(
    raster, points: Sequence[Point], crs: str | None, what: str
) -> list[tuple[tuple[int, int], tuple[float, float]]]:
    """``(cell, point)`` of several points, each named ``what[i]`` in an error."""
    crs = normalise_crs(crs)
    return [point_position(raster, p, crs, f"{what}[{i}]") for i, p in enumerate(points)]


def leg(a: tuple, b: tuple) -> Endpoints:
    """The endpoints from two ``(cell, point)`` pairs (as :func:`locate_all` gives)."""
    return Endpoints(a[0], b[0], a[1], b[1])


def start_of(ends: Endpoints) -> tuple:
    """``(cell, point)`` of the start; ``dest_of`` likewise."""
    return ends.start, ends.p


def dest_of(ends: Endpoints) -> tuple:
    return ends.dest, ends.q


def view_around(raster, ends: Endpoints):
    """``(view, ends in it)``: the raster, or the window piece holding both endpoints."""
    view = raster.view_around(ends.start, ends.dest)
    return view, ends.within(view)


def cell_echo(view, cell: tuple[int, int]) -> dict:
    """Where a request point landed: the cell and its centre in map coordinates.

    ``cell`` is a cell of ``view``; the echo gives whole-raster col and row.
    """
    row, col = int(cell[0]), int(cell[1])
    x, y = view.cell_centre(row, col)
    whole_row, whole_col = view.global_cell(row, col)
    return {
        "col": whole_col,
        "row": whole_row,
        "x": x,
        "y": y,
        "resistance": view.resistance_of(row, col),
    }


def require_passable(view, cell: tuple[int, int], what: str) -> None:
    """Raise ``EndpointNoGo`` naming the cell if ``cell`` of ``view`` is NO-GO."""
    if view.no_go[cell]:
        x, y = view.cell_centre(*cell)
        row, col = view.global_cell(*cell)
        raise EndpointNoGo(
            f"{what} lies in NO-GO cell [col {col}, row {row}] (centre [{x:.2f}, {y:.2f}]) "
            f"of raster {view.name!r}: value {int(view.values[cell])} with max_cost "
            f"{view.max_cost}; move it onto passable ground"
        )
