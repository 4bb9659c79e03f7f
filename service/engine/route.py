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

from service.engine import astar, points
from service.engine.grid import Grid, as_grid
from service.engine.landmarks import Landmarks
from service.errors import NoRoute, SearchTooLarge

#: A band (:func:`search`) may expand this share of the cells the search expanded, and
#: at least ``BAND_MIN_CELLS`` however short the search was.
BAND_SHARE = 0.5
BAND_MIN_CELLS = 256


@dataclass(frozen=True)
class PathResult:
    """A found path: ``cells`` ``(n, 2)`` start to destination, its ``cost``, and the
    number of cells the search ``expanded``.

    ``points`` is the path as a polyline in centre coordinates, from the exact start
    point through cell centres to the exact destination point (the centres of
    ``cells`` when both ends are cells); ``chain`` the flat ids of the centres the
    search tree walked (start's entry to destination's).
    """

    cells: np.ndarray
    cost: float
    expanded: int
    points: np.ndarray | None = None
    chain: np.ndarray | None = None
    #: What the search's queue proves about the cells it did not settle: every open
    #: cell's key is at least this (:class:`~service.engine.reuse.FrontierBound`).
    frontier: float = np.inf

    @property
    def polyline(self) -> np.ndarray:
        """``points``, or the cells' centres for an engine that works in cells."""
        if self.points is not None:
            return self.points
        return np.asarray(self.cells, dtype=np.float64)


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
    start,
    dest,
    sampling: tuple[float, float],
    corner_cutting: bool,
    *,
    landmarks: Landmarks | None = None,
    heuristic: bool = True,
    workspace: astar.Workspace | None = None,
) -> PathResult:
    """:func:`least_cost_path` with the engine's knobs, reporting cells expanded.

    ``start`` and ``dest`` are cells ``(row, col)`` or points in centre coordinates
    (floats, :mod:`.segments`); the path then runs from the exact point
    (:attr:`PathResult.points`).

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
    hscale = grid.min_slowness if heuristic else 0.0
    bounds = landmarks.bounds if landmarks is not None and heuristic else astar.NO_BOUNDS
    return search(grid, ws, start, dest, sampling, corner_cutting, hscale, bounds)


def search(
    grid: Grid,
    ws: astar.Workspace,
    start,
    dest,
    sampling: tuple[float, float],
    corner_cutting: bool,
    hscale: float,
    bounds: tuple = astar.NO_BOUNDS,
    tree=None,
    budget: int = 0,
    band: float = 0.0,
) -> PathResult:
    """Search from ``dest`` (or resume ``tree``, rooted at ``dest``) until ``start`` is
    reached in ``ws``; both are points (centre coordinates) or cells.

    With ``band > 0`` the search goes on, once the path is found, until the queue's
    least key passes the start's key plus ``band`` (:func:`.points.settle_band`;
    expanding at most :data:`BAND_SHARE` of the cells the search did, within ``budget``;
    ``expanded`` counts the search's own): the
    tree it leaves then settles a band around the path, where a unit's next starts will be.

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or ``start`` cannot be reached.
    SearchTooLarge
        If more than ``budget`` cells are expanded.
    """
    rows, cols = grid.shape
    ends = points.ends_of(grid, start, dest, sampling, corner_cutting)
    lut, codes = grid.lut, grid.codes
    if not (np.isfinite(lut[codes[ends.start_cell]]) and np.isfinite(lut[codes[ends.dest_cell]])):
        raise NoRoute(
            f"no route from cell {ends.start_cell} to cell {ends.dest_cell}: an endpoint is NO-GO"
        )
    status, cost, expanded = points.run_search(
        grid, ws, ends, sampling, corner_cutting, hscale, bounds, tree, budget
    )
    if status == astar.BUDGET:
        raise SearchTooLarge(
            f"the route search touched more than {budget} cells and was stopped "
            "(COSTRASTERKIT_MAX_SEARCH_CELLS); ask for a shorter route"
        )
    chain = np.zeros(0, dtype=np.int64)
    frontier = np.inf
    if status == astar.FOUND:
        entry, cost = points.best_entry(ws, ends)
        chain = astar.trace_ids(ws, entry, cols)
        frontier = float(ws.g[rows * cols])  # the start point's key when it settled
        cap = max(int(expanded * BAND_SHARE), BAND_MIN_CELLS)
        if budget > 0:
            cap = min(cap, budget - expanded)
        if band > 0 and cap > 0:
            stop = frontier + band
            frontier, _ = points.settle_band(
                grid, ws, ends, sampling, corner_cutting, hscale, bounds, stop, cap
            )
    else:
        cost = np.inf
    if ends.direct <= cost:
        cost, chain = ends.direct, np.zeros(0, dtype=np.int64)
    if not np.isfinite(cost):
        raise NoRoute(
            f"no route from cell {ends.start_cell} to cell {ends.dest_cell}: "
            "it is closed off by NO-GO"
        )
    pts, cells = points.polyline(ends, chain, cols)
    return PathResult(cells, float(cost), expanded, pts, chain, frontier)


def path_length(cells: np.ndarray, sampling: tuple[float, float]) -> float:
    """Centre-to-centre length of a cell path in map units."""
    d = np.diff(cells, axis=0).astype(np.float64)
    return float(np.hypot(d[:, 0] * sampling[0], d[:, 1] * sampling[1]).sum())
