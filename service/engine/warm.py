"""Compile (or load from numba's on-disk cache) every kernel before the first request.

numba compiles one specialisation per argument type signature, so warming a kernel
once is not enough: each must run with every type a request can hand it. What varies:

* the code dtype: uint8 and uint16 rasters, uint16 or uint32 penalised grids of the
  alternatives, uint32 corridor grids of their polish;
* elevation: float32, read-only as loaded, or a writable copy of a window;
* landmark tables: none (the empty ``NO_BOUNDS``), dense or compact, and a search that
  resumes a cached tree (``restore``) besides a fresh one;
* the graph: 8 or 16 neighbours, planar or 3-D; corner cutting is a runtime flag.

``bench/bench_first_request.py --signatures`` lists what a request still compiles after
this (nothing, for every request kind it sends).
"""

from __future__ import annotations

import numpy as np

from service.engine.alternatives import alternative_paths
from service.engine.cached_walk import walk_cached
from service.engine.costdistance import cost_distance, join_near_centres
from service.engine.grid import Grid
from service.engine.landmarks import build_landmarks
from service.engine.paths import (
    Graph,
    line_cost,
    line_length,
    path_cost,
    shortest_path,
    step_lengths,
)
from service.engine.placing import own_crs_position
from service.engine.resistance import time_step_walk
from service.engine.router import Router, RouterConfig
from service.engine.segments import polyline_cost
from service.engine.slope_walk import slope_polyline_walk
from service.engine.viewshed import add_viewshed
from service.engine.walk import polyline_walk, segment_cells
from service.engine.waypoints import safe_waypoints, safe_waypoints_exact

SIDE = 12
SAMPLING = (1.0, 1.0)


def _grid(dtype) -> tuple[Grid, np.ndarray]:
    """A small grid with a NO-GO wall (so searches go around it) and its labels."""
    codes = np.zeros((SIDE, SIDE), dtype=dtype)
    codes[::3, :] = 1
    codes[2:10, 6] = 2
    lut = np.array([1.0, 2.0, np.inf])
    return Grid(codes, lut), (codes != 2).astype(np.int32)


def _heights(writable: bool) -> np.ndarray:
    heights = np.linspace(0.0, 30.0, SIDE * SIDE, dtype=np.float32).reshape(SIDE, SIDE)
    heights.setflags(write=writable)  # as loaded rasters hold them: read-only
    return heights


def _routers(grid: Grid, labels: np.ndarray) -> None:
    """Fresh searches, reuse-cache reads and resumed searches, with and without tables."""
    dense = build_landmarks(grid, SAMPLING, labels, 2, 1)
    compact = build_landmarks(grid, SAMPLING, labels, 2, 1, compact=True)
    assert dense is not None and compact is not None
    for landmarks, apart in ((None, 0), (dense, 0), (compact, 0), (dense, SIDE), (compact, SIDE)):
        # (tables: bidirectional fresh searches, then one-way ones for ends nearer than
        # bidirectional_min_cells)
        config = RouterConfig(1, landmarks=0, bidirectional_min_cells=apart)
        router = Router(grid, SAMPLING, lambda _cc: labels, config)
        router.landmarks = landmarks
        for corner_cutting in (False, True):
            dest = (SIDE - 1, SIDE - 1)
            router.path((SIDE - 2, SIDE - 2), dest, corner_cutting)  # the direct segment
            router.path((SIDE - 3, SIDE - 3), dest, corner_cutting)  # a short search, saved
            router.path((0, 0), dest, corner_cutting)  # resumes the tree toward dest
            route = router.path((1, 0), dest, corner_cutting)  # read off the tree
            polyline_walk(route.polyline, grid, SAMPLING, 1.0, 4.0, corner_cutting)
            walk_cached(router, (1.25, 0.5), dest, corner_cutting, 1.0, 4.0)  # in one call
            line = route.polyline
            safe_waypoints_exact(line, line[:, ::-1], 0.5, grid.codes, grid.lut, corner_cutting)
            polyline_cost(line, grid.codes, grid.lut, SAMPLING, corner_cutting)
            segment_cells(line[0], line[-1], grid.shape)  # a straight path's cells


def _graphs(corner_cutting: bool) -> list[Graph]:
    graphs = [Graph(corner_cutting, 8), Graph(corner_cutting, 16)]
    for writable in (False, True):
        heights = _heights(writable)
        graphs += [Graph(corner_cutting, 8, heights), Graph(corner_cutting, 16, heights)]
    return graphs


def _slope_points(grid: Grid, graph: Graph) -> None:
    """Slope-true routes from points (one on a move's segment), walked and measured."""
    assert graph.elevation is not None
    for p in ((0.3, 0.2), (0.0, 0.5)):
        found = shortest_path(grid, p, (SIDE - 1.2, SIDE - 1.4), SAMPLING, graph)
        line = found.points
        assert line is not None
        slope_polyline_walk(
            line, grid, graph.elevation, SAMPLING, 1.0, 4.0, graph.corner_cutting, graph.neighbours
        )
        line_cost(line, grid.codes, grid.lut, SAMPLING, graph)
        line_length(line, SAMPLING, graph)


def warm_up() -> None:
    """Run each kernel on tiny grids with every argument type the service uses."""
    start, dest = (0, 0), (SIDE - 1, SIDE - 1)
    for dtype in (np.uint8, np.uint16, np.uint32):
        grid, labels = _grid(dtype)
        _routers(grid, labels)  # uint32: an objective's grid, one table entry a cell
        if dtype != np.uint32:  # rasters' codes
            for corner_cutting in (False, True):
                cost_distance(grid, [start], SAMPLING, corner_cutting, 30.0)
                cost, back = cost_distance(grid, [start, dest], SAMPLING, corner_cutting)
                on = [(0.0, 0.5)]  # a point on a segment: its near centres joined straight
                join_near_centres(on, grid, SAMPLING, corner_cutting, cost, back, 30.0)
        for corner_cutting in (False, True):
            for graph in _graphs(corner_cutting):
                found = shortest_path(grid, start, dest, SAMPLING, graph)
                path_cost(found.cells, grid, SAMPLING, graph)
                step_lengths(found.cells, SAMPLING, graph)
                time_step_walk(
                    found.cells, grid, SAMPLING, 1.0, 4.0, corner_cutting, graph.elevation
                )
                if dtype != np.uint32:
                    alternative_paths(grid, start, dest, SAMPLING, graph, 3, max_searches=3)
                if graph.elevation is not None:
                    _slope_points(grid, graph)
    for writable in (False, True):
        visible = np.zeros((SIDE, SIDE), dtype=bool)
        add_viewshed(visible, _heights(writable), (0, 0), SAMPLING, 1.0, 1.0, 9.0)
    own_crs_position(5.0, 5.0, 1.0, 0.0, -1.0, 10.0, SIDE, SIDE)
    grid, _labels = _grid(np.uint8)
    found = shortest_path(grid, start, dest, SAMPLING, Graph())
    xy = found.cells[:, ::-1].astype(np.float64)
    safe_waypoints(found.cells, xy, 0.5, np.isinf(grid.lut)[grid.codes])
