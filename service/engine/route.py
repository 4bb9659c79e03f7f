"""Least-cost path over the 8-connected cell graph (compiled A*).

The cost of a step ``i -> j`` of length ``s`` is ``s * (slowness_i + slowness_j) / 2``
(scikit-image ``MCP_Geometric`` on ``slowness`` with ``sampling=(res_y, res_x)``); a
path's cost is the sum over its steps, in GO-equivalent metres. By default a diagonal
step whose two orthogonal neighbours are both NO-GO is forbidden; with
``corner_cutting=True`` it is allowed and the cost equals that of
``skimage.graph.route_through_array(..., fully_connected=True, geometric=True)``.

The search is A* from the destination toward the start (:mod:`.astar`), guided by the
octile distance times the smallest slowness and, when given, landmark tables
(:mod:`.landmarks`); both bounds are consistent, so the cost is exactly optimal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.engine import astar
from service.engine.grid import Grid, as_grid
from service.engine.landmarks import Landmarks
from service.errors import NoRoute, SearchTooLarge


@dataclass(frozen=True)
class PathResult:
    """A found path: ``cells`` ``(n, 2)`` start to destination, its ``cost``, and the
    number of cells the search ``expanded``."""

    cells: np.ndarray
    cost: float
    expanded: int


def least_cost_path(
    slowness: np.ndarray | Grid,
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float] = (1.0, 1.0),
    corner_cutting: bool = False,
) -> tuple[np.ndarray, float]:
    """The cheapest path from ``start`` to ``dest`` and its cost.

    Parameters
    ----------
    slowness : 2-D float64 array, or a :class:`~service.engine.grid.Grid`
        ``1 / (1 - r)`` per cell; ``inf`` marks NO-GO. A cost raster (anything
        with ``codes`` and ``lut``) works too.
    start, dest : (row, col)
        Both must be passable.
    sampling : (res_y, res_x)
        Cell size in map units.
    corner_cutting : bool
        Allow diagonal steps between two NO-GO cells.

    Returns
    -------
    cells : (n, 2) int64 array
        The path from ``start`` to ``dest``, both included.
    cost : float
        Summed step costs (``0.0`` when ``start == dest``).

    Raises
    ------
    NoRoute
        If ``dest`` cannot be reached from ``start``.

    Examples
    --------
    >>> s = np.array([[1.0, 9.0], [1.0, 1.0]])
    >>> cells, cost = least_cost_path(s, (0, 0), (1, 1))
    >>> cells.tolist(), round(cost, 6)
    ([[0, 0], [1, 1]], 1.414214)
    """
    found = find_path(as_grid(slowness), start, dest, sampling, corner_cutting)
    return found.cells, found.cost


def find_path(
    grid: Grid,
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float],
    corner_cutting: bool,
    *,
    landmarks: Landmarks | None = None,
    heuristic: bool = True,
    workspace: astar.Workspace | None = None,
) -> PathResult:
    """:func:`least_cost_path` with the engine's knobs, reporting cells expanded.

    Parameters
    ----------
    landmarks : Landmarks, optional
        Landmark potentials (:func:`~service.engine.landmarks.build_landmarks`).
    heuristic : bool
        ``False`` runs plain Dijkstra (no lower bound at all).
    workspace : Workspace, optional
        Scratch arrays to reuse; a fresh one is made if not given.

    Raises
    ------
    NoRoute
        If ``dest`` cannot be reached from ``start``.
    """
    rows, cols = grid.shape
    ws = workspace or astar.Workspace(rows * cols)
    start_id = int(start[0]) * cols + int(start[1])
    dest_id = int(dest[0]) * cols + int(dest[1])
    hscale = grid.min_slowness if heuristic else 0.0
    bounds = landmarks.bounds if landmarks is not None and heuristic else astar.NO_BOUNDS
    cost, expanded = search(grid, ws, start_id, dest_id, sampling, corner_cutting, hscale, bounds)
    return PathResult(astar.trace(ws, start_id, cols), cost, expanded)


def search(
    grid: Grid,
    ws: astar.Workspace,
    start_id: int,
    dest_id: int,
    sampling: tuple[float, float],
    corner_cutting: bool,
    hscale: float,
    bounds: tuple = astar.NO_BOUNDS,
    tree=None,
    budget: int = 0,
) -> tuple[float, int]:
    """Search from ``dest_id`` (or resume ``tree``) until ``start_id`` settles in ``ws``.

    Returns ``(cost, cells expanded)``; the path is ``astar.trace(ws, start_id, cols)``.

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or ``start_id`` cannot be reached.
    """
    rows, cols = grid.shape
    res_y, res_x = float(sampling[0]), float(sampling[1])
    codes, lut = grid.codes, grid.lut
    flat = codes.ravel()
    if not (np.isfinite(lut[flat[start_id]]) and np.isfinite(lut[flat[dest_id]])):
        raise NoRoute(
            f"no route from cell {divmod(start_id, cols)} to cell "
            f"{divmod(dest_id, cols)}: an endpoint is NO-GO"
        )
    if tree is not None:
        astar.resume(ws, tree.ids, tree.g, tree.flag, start_id, cols, res_y, res_x, hscale, bounds)
    else:
        astar.seed_roots(
            ws, np.array([dest_id], dtype=np.int64), start_id, cols, res_y, res_x, hscale, bounds
        )
    status, cost, expanded = astar.run(
        ws,
        codes,
        lut,
        start_id,
        (0, rows, 0, cols),
        (False, False, False, False),
        res_y,
        res_x,
        bool(corner_cutting),
        hscale,
        bounds,
        budget,
    )
    if status == astar.BUDGET:
        raise SearchTooLarge(
            f"the route search touched more than {budget} cells and was stopped "
            "(COSTRASTERKIT_MAX_SEARCH_CELLS); ask for a shorter route"
        )
    if status != astar.FOUND:
        raise NoRoute(
            f"no route from cell {divmod(start_id, cols)} to cell "
            f"{divmod(dest_id, cols)}: it is closed off by NO-GO"
        )
    return cost, expanded


def path_length(cells: np.ndarray, sampling: tuple[float, float]) -> float:
    """Centre-to-centre length of a cell path in map units."""
    d = np.diff(cells, axis=0).astype(np.float64)
    return float(np.hypot(d[:, 0] * sampling[0], d[:, 1] * sampling[1]).sum())
