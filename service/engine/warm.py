"""Compile (or load from numba's on-disk cache) every kernel before the first request."""

from __future__ import annotations

import numpy as np

from service.engine import astar
from service.engine.costdistance import cost_distance
from service.engine.grid import Grid
from service.engine.knight import find_path16
from service.engine.landmarks import build_landmarks
from service.engine.resistance import time_step_walk
from service.engine.reuse import SearchTree
from service.engine.route import find_path
from service.engine.slope import find_path_3d
from service.engine.viewshed import add_viewshed
from service.engine.waypoints import safe_waypoints


def warm_up() -> None:
    """Run each kernel once on tiny grids, for the code dtypes rasters use (uint8, uint16)."""
    for dtype in (np.uint8, np.uint16):
        codes = np.zeros((4, 4), dtype=dtype)
        codes[1, 1] = 2
        lut = np.array([1.0, 2.0, np.inf])
        grid = Grid(codes, lut)
        labels = (codes != 2).astype(np.int32)
        marks = build_landmarks(grid, (1.0, 1.0), labels, 2, 1)
        assert marks is not None
        compact = build_landmarks(grid, (1.0, 1.0), labels, 2, 1, compact=True)
        for landmarks in (None, marks, compact):
            ws = astar.Workspace(codes.size)
            found = find_path(
                grid, (0, 0), (3, 3), (1.0, 1.0), False, landmarks=landmarks, workspace=ws
            )
            ids = astar.trace_ids(ws, 0, 4)
            tree = SearchTree(15, *ws.saved(), ids, found.cells, ws.g[ids])
            tree.path_from(tree.settled_index(0), 4)
            tree.lookup(0, 4)
        time_step_walk(found.cells, grid, (1.0, 1.0), 1.0, 2.0)
        cost_distance(grid, [(0, 0)], (1.0, 1.0), False, 3.0)
        knight = find_path16(grid, (0, 0), (3, 2), (1.0, 1.0), False)
        time_step_walk(np.array([[0, 0], [1, 2]]), grid, (1.0, 1.0), 1.0, 2.0)
        assert len(knight.cells) >= 2
        heights = np.zeros((4, 4), dtype=np.float32)
        find_path_3d(grid, heights, (0, 0), (3, 3), (1.0, 1.0), False)
        find_path16(grid, (0, 0), (3, 2), (1.0, 1.0), False, heights)
        time_step_walk(np.array([[0, 0], [1, 2]]), grid, (1.0, 1.0), 1.0, 2.0, elevation=heights)
    add_viewshed(np.zeros((4, 4), dtype=bool), heights, (0, 0), (1.0, 1.0), 1.0, 1.0, 9.0)
    xy = found.cells[:, ::-1].astype(np.float64)
    safe_waypoints(found.cells, xy, 0.5, np.isinf(lut)[codes])
