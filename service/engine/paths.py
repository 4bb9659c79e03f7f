"""The graph a route lives on, and the plain searches over any of them.

Every least-cost question is asked on one of these graphs over the cell centres:

* ``neighbours`` 8 (king's moves) or 16 (also knight's moves, :mod:`.knight`);
* ``corner_cutting``: whether a diagonal king's move may pass between two NO-GO cells;
* ``elevation``: step lengths are planar, or 3-D over the ground (:mod:`.slope`; from
  exact points over the ground of :mod:`.surface`, :mod:`.slope_points`).

:func:`shortest_path` picks the kernel for a graph; :func:`path_cost` and
:func:`step_lengths` measure a cell path on it. The fast 8-neighbour planar search with
landmarks and a reuse cache is :class:`~service.engine.router.Router`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from service.engine import astar
from service.engine import slope as slope_engine
from service.engine.grid import Grid
from service.engine.knight import find_path16
from service.engine.route import PathResult, find_path
from service.engine.segments import polyline_cost, polyline_length
from service.engine.slope_points import (
    find_path_slope_points,
    slope_polyline_cost,
    slope_polyline_length,
)


@dataclass(frozen=True, eq=False)
class Graph:
    """Which moves a path may make and how long they are."""

    corner_cutting: bool = False
    neighbours: int = 8
    elevation: np.ndarray | None = None

    @property
    def planar_king(self) -> bool:
        """The 8-neighbour planar graph: the one landmarks and the reuse cache serve."""
        return self.neighbours == 8 and self.elevation is None

    def window(self, r0: int, r1: int, c0: int, c1: int) -> Graph:
        """The same graph on the cells ``[r0, r1) x [c0, c1)``."""
        if self.elevation is None:
            return self
        heights = np.ascontiguousarray(self.elevation[r0:r1, c0:c1])
        return Graph(self.corner_cutting, self.neighbours, heights)


def shortest_path(
    grid: Grid,
    start: tuple[float, float],
    dest: tuple[float, float],
    sampling: tuple[float, float],
    graph: Graph,
    workspace: astar.Workspace | None = None,
    bounds: tuple = astar.NO_BOUNDS,
) -> PathResult:
    """The least-cost path from ``start`` to ``dest`` on ``graph`` (A*, exact): for
    16 neighbours or slope-true distance, ``bounds`` (the 8-neighbour landmark tables of
    ``grid``, or of a grid nowhere dearer) tighten its bound.

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or ``dest`` cannot be reached from ``start``.
    """
    if graph.elevation is not None:  # from the exact points (centres: the cell search's)
        return find_path_slope_points(
            grid,
            graph.elevation,
            start,
            dest,
            sampling,
            graph.corner_cutting,
            graph.neighbours,
            bounds,
            workspace,
        )
    if graph.neighbours == 16:
        # The plain engine joins cell centres: a point's cell (floor(x + 1/2)).
        a = (math.floor(start[0] + 0.5), math.floor(start[1] + 0.5))
        b = (math.floor(dest[0] + 0.5), math.floor(dest[1] + 0.5))
        return find_path16(
            grid, a, b, sampling, graph.corner_cutting, bounds=bounds, workspace=workspace
        )
    return find_path(grid, start, dest, sampling, graph.corner_cutting, workspace=workspace)


def step_lengths(cells: np.ndarray, sampling: tuple[float, float], graph: Graph) -> np.ndarray:
    """Length of each step of a cell path on ``graph`` (3-D with its elevation)."""
    return slope_engine.step_lengths(cells, sampling, graph.elevation)


def line_cost(points, codes, lut, sampling, graph: Graph) -> float:
    """The cost of a polyline in centre coordinates on ``graph`` (planar, or slope-true
    over its elevation, which must be on the shape of ``codes``)."""
    if graph.elevation is None:
        return polyline_cost(points, codes, lut, sampling, graph.corner_cutting)
    return slope_polyline_cost(
        points, codes, lut, graph.elevation, sampling, graph.corner_cutting, graph.neighbours
    )


def line_length(points, sampling, graph: Graph) -> float:
    """The length of a polyline: planar, or 3-D over the ground of ``graph``."""
    if graph.elevation is None:
        return polyline_length(points, sampling)
    return slope_polyline_length(points, graph.elevation, sampling, graph.neighbours)


def mean_slowness(cells: np.ndarray, grid: Grid) -> np.ndarray:
    """Per step, the mean slowness of the cells its segment crosses: the two end cells of
    a king's move, the four of a knight's (``inf`` where one is NO-GO)."""
    return step_means(cells, grid.slowness_at)


def step_means(cells: np.ndarray, value_at) -> np.ndarray:
    """Per step, the mean of ``value_at(rows, cols)`` over the cells its segment crosses
    (each crossed for an equal share of the step: halves, or a knight's quarters)."""
    cells = np.asarray(cells, dtype=np.int64)
    a, b = cells[:-1], cells[1:]
    s = value_at(cells[:, 0], cells[:, 1])
    mean = (s[:-1] + s[1:]) / 2.0
    d = b - a
    knight = (np.abs(d) == 2).any(axis=1)
    if knight.any():
        ka, kb, kd = a[knight], b[knight], d[knight]
        along_cols = np.abs(kd[:, 1]) == 2
        # The two crossed cells: beside ``a`` and beside ``b`` along the long axis.
        c1 = np.where(
            along_cols[:, None],
            np.column_stack((ka[:, 0], ka[:, 1] + kd[:, 1] // 2)),
            np.column_stack((ka[:, 0] + kd[:, 0] // 2, ka[:, 1])),
        )
        c2 = np.where(
            along_cols[:, None],
            np.column_stack((kb[:, 0], ka[:, 1] + kd[:, 1] // 2)),
            np.column_stack((ka[:, 0] + kd[:, 0] // 2, kb[:, 1])),
        )
        s1 = value_at(c1[:, 0], c1[:, 1])
        s2 = value_at(c2[:, 0], c2[:, 1])
        mean[knight] = (s[:-1][knight] + s1 + s2 + s[1:][knight]) / 4.0
    return mean


def path_cost(cells: np.ndarray, grid: Grid, sampling: tuple[float, float], graph: Graph) -> float:
    """Summed step costs of ``cells`` on ``grid`` and ``graph`` (``inf`` across NO-GO)."""
    if len(cells) < 2:
        return 0.0
    return float((step_lengths(cells, sampling, graph) * mean_slowness(cells, grid)).sum())
