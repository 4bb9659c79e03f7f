"""Bidirectional ALT: one search from the start, one from the destination, meeting halfway.

Both searches are A* with the *average* potential ``p(v) = (pi_t(v) - pi_s(v)) / 2``,
where ``pi_t`` is the consistent bound toward the destination (octile and landmarks, as
:mod:`.astar`) and ``pi_s`` the one toward the start. ``p`` is consistent forward and
``-p`` backward (each is half a consistent bound minus half another), so both searches
are Dijkstra on the same reduced costs ``w(u, v) - p(u) + p(v) >= 0`` and every cell a
side settles has its exact cost from that side's end. The searches stop as soon as the
two queue minima sum to at least ``mu``, the cheapest start-to-destination cost seen on
an edge between the two trees; that is the classic stopping rule of bidirectional
Dijkstra on reduced costs, so ``mu`` is the least cost. Each side's heap may hold stale
entries (lazy deletion), whose keys are never below the side's true minimum, so the rule
only ever waits longer.

Points: the forward roots are the start's entries at their segments' costs, the
backward roots the destination's; the bounds are those of :func:`.astar.point_target`
toward each point, which stay consistent on every grid step. The direct segment
between neighbouring end cells is compared by the caller.

The backward side's settled cells are a search tree rooted at the destination, exact
like the one a unidirectional search leaves, so the reuse cache keeps it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from service.engine import astar, astar_kernel, points
from service.engine import bidirectional_kernel as kernel
from service.engine.grid import Grid
from service.engine.route import PathResult
from service.errors import NoRoute, SearchTooLarge

BUDGET = kernel.BUDGET


class BiWorkspace:
    """Scratch memory of bidirectional searches on ``n`` cells: one 32-byte record a cell
    (lazily paged; layout in :mod:`.bidirectional_kernel`), two heaps, two visited lists."""

    def __init__(self, n: int) -> None:
        self.n = n
        buf = np.zeros((n + 1) * 32, dtype=np.uint8)
        self.rec = buf.view(np.float64).reshape(n + 1, 4)
        self.word = buf.view(np.uint32).reshape(n + 1, 8)
        self.heaps = [np.empty(4096, dtype=t) for t in (np.float64, np.int32) * 2]
        self.visited = [np.empty(4096, dtype=np.int64), np.empty(4096, dtype=np.int64)]
        self.nvis = [0, 0]
        self.gen = 0

    def begin(self) -> int:
        """Start a new search generation (clears the states when it would overflow)."""
        self.gen += 1
        if self.gen >= astar_kernel.GEN_LIMIT:
            self.word[:] = 0
            self.gen = 1
        self.nvis = [0, 0]
        return self.gen

    def saved(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The backward side as :meth:`~.astar.Workspace.saved`: visited ids (sorted),
        their cost to the destination and flag."""
        ids = np.sort(self.visited[1][: self.nvis[1]])
        flag = (self.word[ids, kernel.STATE + 1] & astar.FLAG_MASK).astype(np.int8)
        return ids, self.rec[ids, 1].copy(), flag


@dataclass(frozen=True)
class Meeting:
    """A finished bidirectional search: status (:data:`~.astar.FOUND`, ``EXHAUSTED`` or
    :data:`BUDGET`), the least cost start point to destination point through cells, the
    chain of cell ids (start's entry to destination's), each chain cell's cost to the
    destination point, and the cells both sides expanded."""

    status: int
    cost: float
    chain: np.ndarray
    chain_cost: np.ndarray
    expanded: int


def search(
    grid: Grid,
    ws: BiWorkspace,
    ends: points.Ends,
    sampling: tuple[float, float],
    corner_cutting: bool,
    hscale: float,
    bounds: tuple = astar.NO_BOUNDS,
    budget: int = 0,
) -> Meeting:
    """Search between the points of ``ends`` in ``ws`` (see the module text)."""
    rows, cols = grid.shape
    n = rows * cols
    toward_start = points.target_of(ends, grid.shape, sampling, hscale, bounds)
    aim_dest = ends.dest_cell[0] * cols + ends.dest_cell[1]
    dest_ids, dest_cost = points.dest_entries(grid, ends, sampling, corner_cutting)
    toward_dest = astar.point_target(n, aim_dest, dest_ids, dest_cost, sampling, hscale, bounds)
    tables, row_of = bounds
    roots = np.concatenate((ends.start_ids, dest_ids)).astype(np.int64)
    g0 = np.concatenate((ends.start_cost, dest_cost)).astype(np.float64)
    side_of = np.repeat(np.array([0, 1], dtype=np.int64), (ends.start_ids.size, dest_ids.size))
    gen = ws.begin()
    hkf, hnf, hkb, hnb = ws.heaps
    out = kernel.search(
        grid.codes,
        grid.lut,
        roots,
        g0,
        side_of,
        toward_dest.aim,
        toward_dest.hoff,
        toward_dest.dk,
        toward_start.aim,
        toward_start.hoff,
        toward_start.dk,
        float(sampling[0]),
        float(sampling[1]),
        bool(corner_cutting),
        hscale,
        tables,
        row_of,
        ws.rec,
        ws.word,
        gen,
        hkf,
        hnf,
        hkb,
        hnb,
        ws.visited[0],
        ws.visited[1],
        int(budget),
    )
    status, mu, a, b, expanded = out[:5]
    hkf, hnf, visf, nvf, hkb, hnb, visb, nvb = out[5:]
    ws.heaps = [hkf, hnf, hkb, hnb]
    ws.visited, ws.nvis = [visf, visb], [nvf, nvb]
    if status != astar.FOUND:
        empty = np.zeros(0, dtype=np.int64)
        return Meeting(int(status), np.inf, empty, np.zeros(0), int(expanded))
    head = kernel.trace(ws.word, 0, int(a), cols)[::-1]  # start's entry .. a
    tail = kernel.trace(ws.word, 1, int(b), cols)  # b .. destination's entry
    if a == b:
        tail = tail[1:]
    chain = np.concatenate((head, tail))
    chain_cost = np.concatenate((mu - ws.rec[head, 0], ws.rec[tail, 1]))
    return Meeting(int(status), float(mu), chain, chain_cost, int(expanded))


def find_route(
    grid: Grid,
    ws: BiWorkspace,
    ends: points.Ends,
    sampling: tuple[float, float],
    corner_cutting: bool,
    hscale: float,
    bounds: tuple = astar.NO_BOUNDS,
    budget: int = 0,
) -> tuple[PathResult, Meeting]:
    """The least-cost path between the points of ``ends``, as :func:`.route.search` answers
    it, and the :class:`Meeting` it came from (the direct segment wins when no dearer).

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or the destination cannot be reached.
    SearchTooLarge
        If the two sides expand more than ``budget`` cells together.
    """
    lut, codes = grid.lut, grid.codes
    if not (np.isfinite(lut[codes[ends.start_cell]]) and np.isfinite(lut[codes[ends.dest_cell]])):
        raise NoRoute(
            f"no route from cell {ends.start_cell} to cell {ends.dest_cell}: an endpoint is NO-GO"
        )
    met = search(grid, ws, ends, sampling, corner_cutting, hscale, bounds, budget)
    if met.status == BUDGET:
        raise SearchTooLarge(
            f"the route search touched more than {budget} cells and was stopped "
            "(COSTRASTERKIT_MAX_SEARCH_CELLS); ask for a shorter route"
        )
    cost, chain = met.cost, met.chain
    if ends.direct <= cost:
        cost, chain = ends.direct, np.zeros(0, dtype=np.int64)
    if not np.isfinite(cost):
        raise NoRoute(
            f"no route from cell {ends.start_cell} to cell {ends.dest_cell}: "
            "it is closed off by NO-GO"
        )
    pts, cells = points.polyline(ends, chain, grid.shape[1])
    return PathResult(cells, float(cost), met.expanded, pts, chain), met


def tree_arrays(
    ws: BiWorkspace, met: Meeting, cols: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the reuse cache keeps of a meeting: ``(ids, g, flag)`` as
    :meth:`~.astar.Workspace.saved`, of the backward side plus the chain's forward half.

    The forward half's cells join as *queued* cells (no :data:`~.astar.CLOSED` bit) at
    their exact cost to the destination, each pointing at the next cell of the chain: a
    resumed search may settle them from there (a label that is a real path's cost is
    always allowed), and a lookup finds them on the saved path.
    """
    ids, g, flag = ws.saved()
    chain = met.chain
    if chain.size == 0:
        return ids, g, flag
    at = np.minimum(np.searchsorted(ids, chain), max(ids.size - 1, 0))
    known = (ids[at] == chain) if ids.size else np.zeros(chain.size, dtype=bool)
    closed = known & ((flag[at] & astar.CLOSED) != 0) if ids.size else known
    step = np.zeros(chain.size, dtype=np.int8)
    dr = chain[:-1] // cols - chain[1:] // cols
    dc = chain[:-1] % cols - chain[1:] % cols
    lookup = {(int(r), int(c)): k for k, (r, c) in enumerate(zip(astar.DR, astar.DC))}
    step[:-1] = [lookup[(int(r), int(c))] for r, c in zip(dr, dc)]
    better = ~closed & (np.arange(chain.size) < chain.size - 1)
    better &= ~known | (met.chain_cost < np.where(known, g[at], np.inf))
    update = better & known
    g, flag = g.copy(), flag.copy()
    g[at[update]] = met.chain_cost[update]
    flag[at[update]] = step[update]
    new = better & ~known
    ids = np.concatenate((ids, chain[new]))
    g = np.concatenate((g, met.chain_cost[new]))
    flag = np.concatenate((flag, step[new]))
    order = np.argsort(ids, kind="stable")
    return ids[order], g[order], flag[order]
