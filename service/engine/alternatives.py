"""Several good routes, not near-copies: the iterative penalty method.

After the optimum is found, the cells near every route found so far are made dearer
(their slowness multiplied by ``penalty`` once per route that passes near them) and the
search runs again. A path the penalised search finds is *polished*: the real-cost
optimum inside a corridor of ``corridor_cells`` around it replaces it, so a reported
route is locally optimal on the real raster. It is accepted when its real cost is
within ``max_stretch`` of the optimum and it shares at most ``max_shared`` of its length
with every accepted route (a step is shared when both its cells lie within
``corridor_cells`` cells, Chebyshev, of the other route). Every cost reported is the
cost on the real raster, never on a penalised one.

From exact points (``ends``, centre coordinates) the penalised searches still run
between the two cells, but the polish runs from the start point to the destination
point: every route reported is a polyline from the given start to the given destination
through cell centres, its cost that polyline's (the joins of :mod:`.segments`), as the
optimum's is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from service.engine import astar
from service.engine.grid import Grid
from service.engine.knight import find_path16_points
from service.engine.paths import Graph, line_cost, path_cost, shortest_path, step_lengths

#: Most times one cell's slowness is multiplied by the penalty.
MAX_LEVEL = 12


@dataclass(frozen=True)
class Alternative:
    """A route: ``cells`` start to destination, its real ``cost`` and the largest
    ``shared_share`` of length it has in common with a cheaper accepted route; from exact
    points, ``points`` the polyline (start point, centres, destination point) costed."""

    cells: np.ndarray
    cost: float
    shared_share: float
    points: np.ndarray | None = None


@dataclass
class Alternatives:
    """Routes found (cheapest first), searches run, and why fewer than asked came back."""

    routes: list[Alternative]
    searches: int
    note: str | None = None
    rejected: dict = field(default_factory=dict)


def _box(cells: np.ndarray, margin: int, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    r0, c0 = cells.min(axis=0) - margin
    r1, c1 = cells.max(axis=0) + margin + 1
    return max(int(r0), 0), min(int(r1), shape[0]), max(int(c0), 0), min(int(c1), shape[1])


def corridor(cells: np.ndarray, width: int, shape: tuple[int, int]):
    """``(box, mask)``: cells within ``width`` (Chebyshev) of the path, in its box."""
    r0, r1, c0, c1 = box = _box(cells, width, shape)
    mask = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    mask[cells[:, 0] - r0, cells[:, 1] - c0] = True
    if width > 0:
        mask = ndimage.maximum_filter(mask, size=2 * width + 1, mode="constant")
    return box, mask


def shared_share(
    cells: np.ndarray,
    other: np.ndarray,
    width: int,
    shape: tuple[int, int],
    sampling: tuple[float, float],
) -> float:
    """Share of the length of ``cells`` whose steps lie within ``width`` cells of ``other``.

    Examples
    --------
    >>> a = np.array([[0, c] for c in range(5)])
    >>> shared_share(a, a[:3], 0, (1, 5), (1.0, 1.0))
    0.5
    """
    lengths = step_lengths(cells, sampling, Graph())
    total = float(lengths.sum())
    if total == 0.0:
        return 1.0
    (r0, r1, c0, c1), mask = corridor(other, width, shape)
    rows, cols = cells[:, 0], cells[:, 1]
    inside = (rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)
    near = np.zeros(len(cells), dtype=bool)
    near[inside] = mask[rows[inside] - r0, cols[inside] - c0]
    return float(lengths[near[:-1] & near[1:]].sum() / total)


def _pairwise(cells, accepted, width, shape, sampling) -> float:
    worst = 0.0
    for route in accepted:
        worst = max(
            worst,
            shared_share(cells, route.cells, width, shape, sampling),
            shared_share(route.cells, cells, width, shape, sampling),
        )
    return worst


def _penalised(grid: Grid, level: np.ndarray, penalty: float) -> Grid:
    size = grid.lut.size
    top = int(level.max())
    lut = np.concatenate([grid.lut * penalty**lv for lv in range(top + 1)])
    dtype = np.uint16 if lut.size <= np.iinfo(np.uint16).max else np.uint32
    return Grid(grid.codes.astype(dtype) + level.astype(dtype) * size, lut)


def _polish(grid: Grid, cells: np.ndarray, sampling, graph: Graph, width, ends=None):
    """``(cells, cost, points)``: the real-cost optimum between the ends of ``cells``
    (or the points ``ends``, then ``points`` its polyline) inside its corridor.

    The corridor is at least one cell wide so a diagonal step of the path keeps the
    orthogonal neighbours that make it legal without corner cutting (and the two cells a
    knight's move crosses).
    """
    (r0, r1, c0, c1), mask = corridor(cells, max(width, 1), grid.shape)
    size = grid.lut.size
    codes = grid.codes[r0:r1, c0:c1].astype(np.uint32)
    codes[~mask] = size
    sub = Grid(np.ascontiguousarray(codes), np.append(grid.lut, np.inf))
    offset = np.array([r0, c0])
    if ends is None:
        found = shortest_path(
            sub,
            tuple(cells[0] - offset),
            tuple(cells[-1] - offset),
            sampling,
            graph.window(r0, r1, c0, c1),
        )
        polished = found.cells + offset
        return polished, path_cost(polished, grid, sampling, graph), None
    p, q = ((float(x[0] - r0), float(x[1] - c0)) for x in ends)
    found = _between_points(sub, p, q, sampling, graph.window(r0, r1, c0, c1))
    points = found.points + offset
    return found.cells + offset, line_cost(points, grid.codes, grid.lut, sampling, graph), points


def _between_points(grid: Grid, p, q, sampling, graph: Graph):
    """The least-cost path between two points (its ``points`` the polyline)."""
    if graph.neighbours == 16 and graph.elevation is None:
        found = find_path16_points(grid, p, q, sampling, graph.corner_cutting)
    else:
        found = shortest_path(grid, p, q, sampling, graph)
    assert found.points is not None
    return found


def alternative_paths(
    grid: Grid,
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float],
    graph: Graph,
    k: int,
    *,
    max_stretch: float = 1.3,
    max_shared: float = 0.5,
    corridor_cells: int = 3,
    penalty: float = 2.0,
    max_searches: int | None = None,
    optimum: tuple[np.ndarray, float] | None = None,
    ends: tuple | None = None,
    optimum_points: np.ndarray | None = None,
) -> Alternatives:
    """Up to ``k`` routes from ``start`` to ``dest``, cheapest first, the optimum first.

    Parameters
    ----------
    grid : Grid
        The cost grid whose path costs are minimised and reported; ``start`` and ``dest``
        passable and connected.
    graph : Graph
        The moves paths may make (neighbours, corner cutting, 3-D lengths).
    k : int
        Routes wanted, ``>= 1``.
    max_stretch : float
        Largest accepted ``cost / optimum`` (``>= 1``).
    max_shared : float
        Largest share of length two routes may have in common, ``0..1``.
    corridor_cells : int
        Width (cells, each side) of the corridor a shared step lies in, and of the
        penalty band and polish corridor.
    penalty : float
        Factor on the slowness of cells near a found route (``> 1``).
    max_searches : int, optional
        Penalised searches to try (default ``3 k + 2``).
    optimum : (cells, cost), optional
        The least-cost path, if already known (saves the first search).
    ends : (start point, destination point), optional
        Exact points (centre coordinates) in the ``start`` and ``dest`` cells: each route
        is polished from one to the other and carries its polyline (``optimum`` must then
        be the optimum from these points, and ``optimum_points`` its polyline).

    Raises
    ------
    NoRoute
        If ``dest`` cannot be reached from ``start``.
    ValueError
        If ``k < 1``, ``max_stretch < 1`` or ``penalty <= 1``.
    """
    if k < 1 or not max_stretch >= 1.0 or not penalty > 1.0:
        raise ValueError("need k >= 1, max_stretch >= 1 and penalty > 1")
    shape = grid.shape
    workspace = astar.Workspace(shape[0] * shape[1])
    if optimum is None and ends is not None:
        found = _between_points(grid, ends[0], ends[1], sampling, graph)
        optimum, optimum_points = (found.cells, found.cost), found.points
    elif optimum is None:
        found = shortest_path(grid, start, dest, sampling, graph, workspace=workspace)
        optimum = (found.cells, found.cost)
    routes = [Alternative(np.asarray(optimum[0]), float(optimum[1]), 0.0, optimum_points)]
    limit = max_stretch * routes[0].cost * (1.0 + 1e-12)
    budget = 3 * k + 2 if max_searches is None else max_searches
    rejected = {"stretch": 0, "similar": 0}
    if len(routes[0].cells) < 2:
        return Alternatives(routes, 1, "start and destination share a cell: one route", rejected)
    level = np.zeros(shape, dtype=np.uint8)
    _raise_level(level, routes[0].cells, corridor_cells)
    searches, note = 1, None
    while len(routes) < k:
        if searches > budget:
            note = "searches"
            break
        found = shortest_path(
            _penalised(grid, level, penalty), start, dest, sampling, graph, workspace=workspace
        )
        searches += 1
        cells, cost, points = _polish(grid, found.cells, sampling, graph, corridor_cells, ends)
        if cost > limit:
            rejected["stretch"] += 1
            note = "stretch"
            break
        _raise_level(level, found.cells, corridor_cells)
        share = _pairwise(cells, routes, corridor_cells, shape, sampling)
        if share > max_shared:
            rejected["similar"] += 1
            continue
        routes.append(Alternative(cells, cost, share, points))
    routes = _ranked(routes, corridor_cells, shape, sampling)
    if len(routes) < k:
        note = _why(len(routes), k, note, max_stretch, max_shared, corridor_cells, searches)
    return Alternatives(routes, searches, note, rejected)


def _ranked(routes: list[Alternative], width, shape, sampling) -> list[Alternative]:
    """Cheapest first, each ``shared_share`` measured against the cheaper routes only
    (the penalised searches need not find them in order of cost)."""
    ranked: list[Alternative] = []
    for route in sorted(routes, key=lambda r: r.cost):
        share = _pairwise(route.cells, ranked, width, shape, sampling) if ranked else 0.0
        ranked.append(Alternative(route.cells, route.cost, share, route.points))
    return ranked


def _raise_level(level: np.ndarray, cells: np.ndarray, width: int) -> None:
    (r0, r1, c0, c1), mask = corridor(cells, width, level.shape)
    view = level[r0:r1, c0:c1]
    view[mask & (view < MAX_LEVEL)] += 1


def _why(found, k, reason, max_stretch, max_shared, corridor_cells, searches) -> str:
    differ = (
        f"differ enough (at most {max_shared:.0%} of length shared within {corridor_cells} cells)"
    )
    if reason == "stretch":
        return f"only {found} of {k} routes within {max_stretch:g}x the optimum {differ}"
    return f"only {found} of {k} routes found that {differ} after {searches} searches"
