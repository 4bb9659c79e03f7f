"""Accumulated cost from sources to every cell (GRASS ``r.cost`` / ArcGIS *Distance
Accumulation*), with the back-link direction of each cell.

A full multi-source Dijkstra over the same 8-connected graph as :mod:`.route` (step
``i -> j`` of length ``s`` costs ``s * (slowness_i + slowness_j) / 2``), optionally cut
off at a maximum cost: cells dearer than that are left unreached. With
``corner_cutting=True`` the costs equal scikit-image ``MCP_Geometric.find_costs``.

Back-link codes (:data:`DIRECTION_CODES`), the direction of the first step from a
cell back toward its source, clockwise from east as ArcGIS numbers them::

    6 7 8        NW  N  NE
    5 0 1         W  .  E        0 = a source cell
    4 3 2        SW  S  SE       255 = unreached (NO-GO, cut off, or beyond max cost)
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.grid import Grid, as_grid
from service.engine.heap import pop, push, room
from service.engine.segments import cell_of, entries, joins_on_segment, segment_cost

SOURCE, UNREACHED = 0, 255
#: ``code -> (d_row, d_col)`` of the back-link step (row grows southward).
DIRECTION_CODES = {
    1: (0, 1),
    2: (1, 1),
    3: (1, 0),
    4: (1, -1),
    5: (0, -1),
    6: (-1, -1),
    7: (-1, 0),
    8: (-1, 1),
}

# Forward moves, and for each the back-link code of the cell it reaches (the step back
# is the opposite move).
_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)
_BACK = np.array([3, 7, 1, 5, 2, 4, 8, 6], dtype=np.uint8)


def cost_distance(
    slowness: np.ndarray | Grid,
    sources,
    sampling: tuple[float, float] = (1.0, 1.0),
    corner_cutting: bool = False,
    max_cost: float = np.inf,
    source_costs=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Least accumulated cost from the nearest source to every cell, and its back-link.

    ``source_costs`` (one per source, default 0) start the sources at a cost: the cells
    where exact points join the graph (:func:`point_sources`) start at their segments'
    costs, and their back-link is 0 (straight on to the point).

    Parameters
    ----------
    slowness : 2-D float64 array, or a :class:`~service.engine.grid.Grid`
        ``1 / (1 - r)`` per cell; ``inf`` marks NO-GO.
    sources : sequence of (row, col)
        Start cells (cost 0); NO-GO ones are ignored.
    sampling : (res_y, res_x)
        Cell size in map units.
    corner_cutting : bool
        Allow diagonal steps between two NO-GO cells.
    max_cost : float
        Cells whose cost exceeds this are left unreached (and not searched past).

    Returns
    -------
    cost : 2-D float64 array
        GO-equivalent metres; ``inf`` where unreached.
    direction : 2-D uint8 array
        Back-link codes (see the module docstring).

    Raises
    ------
    ValueError
        If there is no source, a source lies outside the grid, or ``max_cost`` is
        negative or NaN.

    Examples
    --------
    >>> cost, back = cost_distance(np.array([[1.0, 3.0], [np.inf, 1.0]]), [(0, 0)])
    >>> cost.round(6).tolist(), back.tolist()
    ([[0.0, 2.0], [inf, 1.414214]], [[0, 5], [255, 6]])
    """
    grid = as_grid(slowness)
    rows, cols = grid.shape
    cells = np.asarray(sources, dtype=np.int64).reshape(-1, 2)
    if cells.shape[0] == 0:
        raise ValueError("cost_distance needs at least one source cell")
    inside = ((cells >= 0) & (cells < np.array([rows, cols]))).all(axis=1)
    if not inside.all():
        raise ValueError(
            f"source cell {cells[~inside][0].tolist()} is outside the {rows} x {cols} grid"
        )
    if not max_cost >= 0:
        raise ValueError(f"max_cost must be >= 0, got {max_cost}")
    cost = np.full((rows, cols), np.inf)
    back = np.full((rows, cols), UNREACHED, dtype=np.uint8)
    if source_costs is None:
        start = np.zeros(cells.shape[0])
    else:
        start = np.asarray(source_costs, dtype=np.float64).reshape(-1)
    _dijkstra(
        grid.codes,
        grid.lut,
        cells,
        start,
        float(sampling[0]),
        float(sampling[1]),
        bool(corner_cutting),
        float(max_cost),
        cost,
        back,
    )
    return cost, back


@numba.njit(cache=True, nogil=True)
def _dijkstra(
    codes, lut, sources, start, res_y, res_x, corner_cutting, max_cost, cost, back
):  # pragma: no cover - compiled
    rows, cols = codes.shape
    done = np.zeros((rows, cols), dtype=np.bool_)
    half = np.empty(8, dtype=np.float64)
    for k in range(8):
        half[k] = np.hypot(_DR[k] * res_y, _DC[k] * res_x) / 2.0
    hkey = np.empty(max(1024, sources.shape[0]), dtype=np.float64)
    hnode = np.empty(hkey.size, dtype=np.int32)
    size = 0
    for i in range(sources.shape[0]):
        r, c = sources[i, 0], sources[i, 1]
        if lut[codes[r, c]] == np.inf or cost[r, c] <= start[i] or start[i] > max_cost:
            continue
        cost[r, c] = start[i]
        back[r, c] = 0
        push(hkey, hnode, size, start[i], r * cols + c)
        size += 1
    while size > 0:
        u, du, size = pop(hkey, hnode, size)
        ur = u // cols
        uc = u - ur * cols
        if done[ur, uc] or du > cost[ur, uc]:
            continue
        done[ur, uc] = True
        su = lut[codes[ur, uc]]
        if size + 8 > hkey.size:
            hkey, hnode = room(hkey, hnode, size + 8)
        for k in range(8):
            vr = ur + _DR[k]
            vc = uc + _DC[k]
            if vr < 0 or vr >= rows or vc < 0 or vc >= cols or done[vr, vc]:
                continue
            sv = lut[codes[vr, vc]]
            if sv == np.inf:
                continue
            if k >= 4 and not corner_cutting:
                if lut[codes[ur, vc]] == np.inf and lut[codes[vr, uc]] == np.inf:
                    continue
            nd = du + half[k] * (su + sv)
            if nd > max_cost or nd >= cost[vr, vc]:
                continue
            cost[vr, vc] = nd
            back[vr, vc] = _BACK[k]
            push(hkey, hnode, size, nd, vr * cols + vc)
            size += 1


def point_sources(points, grid: Grid, sampling, corner_cutting: bool):
    """``(cells, costs)``: where the exact points (centre coordinates) join the graph,
    each at its segment's cost (a point at its cell's centre: that cell, at 0)."""
    rows, cols = grid.shape
    out_cells, out_costs = [], []
    for p in points:
        pr, pc = float(p[0]), float(p[1])
        a = cell_of(pr, pc, rows, cols)
        if (pr, pc) == (float(a[0]), float(a[1])):
            out_cells.append(np.array([a], dtype=np.int64))
            out_costs.append(np.zeros(1))
            continue
        res_y, res_x = float(sampling[0]), float(sampling[1])
        ids, costs = entries(pr, pc, grid.codes, grid.lut, res_y, res_x, corner_cutting)
        out_cells.append(np.column_stack((ids // cols, ids % cols)))
        out_costs.append(costs)
    return np.vstack(out_cells).astype(np.int64), np.concatenate(out_costs)


def join_near_centres(points, grid: Grid, sampling, corner_cutting: bool, cost, back, budget):
    """Give the centres near a point on a segment their straight cost from it, in place.

    A point on a move's segment joins the graph at that segment's ends only
    (:func:`~.segments.entries`), but a route from it to a destination in a neighbouring
    cell also goes straight (:func:`~.segments.joins_directly`). So the cost to the
    centre of each such cell is the cheaper of the two, and those cells are sources of
    their own (back-link :data:`SOURCE`); nothing propagates from them, as no route
    through them would start that way.
    """
    rows, cols = grid.shape
    res_y, res_x, cc = float(sampling[0]), float(sampling[1]), bool(corner_cutting)
    for p in points:
        pr, pc = float(p[0]), float(p[1])
        if not joins_on_segment(pr, pc, grid.codes, grid.lut, res_y, res_x, cc, _DR, _DC):
            continue
        ar, ac = cell_of(pr, pc, rows, cols)
        near = [(ar, ac)] + [(ar + r, ac + c) for r, c in zip(_DR.tolist(), _DC.tolist())]
        for r, c in near:
            if 0 <= r < rows and 0 <= c < cols:
                straight = segment_cost(
                    pr, pc, float(r), float(c), grid.codes, grid.lut, res_y, res_x, cc
                )
                if straight < cost[r, c] and straight <= budget:
                    cost[r, c], back[r, c] = straight, SOURCE
