"""16-neighbour routing: the 8 king's moves plus the 8 knight's moves ``(±1, ±2), (±2, ±1)``.

An 8-connected path overstates a straight distance by up to ~8 %; knight's moves bring
that to ~3 %. A knight's move from ``a`` to ``b`` crosses two more cells ``c1, c2``
(the cell beside ``a`` and the one beside ``b`` along its long axis): its segment runs
exactly a quarter of its length in each of ``a, c1, c2, b``, so it costs
``s * (slowness_a + slowness_c1 + slowness_c2 + slowness_b) / 4`` (GRASS ``r.cost -k``'s
rule), and it is blocked where any of the four is NO-GO. King's moves cost as in
:mod:`.route` (with the same diagonal-squeeze rule).

The search is A* from the start with the Euclidean distance times the smallest slowness
as its bound: every move of length ``s`` costs at least ``s * min_slowness`` and
Euclidean distance obeys the triangle inequality, so the bound is consistent and the
cost exact. (The octile bound of the 8-neighbour engine is *not* a lower bound here.)
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.grid import Grid
from service.engine.heap import pop, push, room
from service.engine.route import PathResult
from service.errors import NoRoute

#: Moves: 4 orthogonal, 4 diagonal, 8 knight's.
DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1, -1, -1, 1, 1, -2, -2, 2, 2], dtype=np.int64)
DC = np.array([0, 0, -1, 1, -1, 1, -1, 1, -2, 2, -2, 2, -1, 1, -1, 1], dtype=np.int64)


def crossed_cells(ra: int, ca: int, rb: int, cb: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """The two cells a knight's move ``a -> b`` passes through, in the order crossed.

    >>> crossed_cells(0, 0, 1, 2), crossed_cells(0, 0, 2, -1)
    (((0, 1), (1, 1)), ((1, 0), (1, -1)))
    """
    dr, dc = rb - ra, cb - ca
    if abs(dc) == 2:
        sc = 1 if dc > 0 else -1
        return (ra, ca + sc), (rb, ca + sc)
    sr = 1 if dr > 0 else -1
    return (ra + sr, ca), (ra + sr, cb)


def find_path16(
    grid: Grid,
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float],
    corner_cutting: bool,
    elevation: np.ndarray | None = None,
) -> PathResult:
    """The least-cost 16-neighbour path from ``start`` to ``dest`` (both passable).

    Parameters
    ----------
    grid : Grid
        Codes and slowness table (``inf`` = NO-GO).
    start, dest : (row, col)
    sampling : (res_y, res_x)
        Cell size in map units.
    corner_cutting : bool
        Allow diagonal king's moves between two NO-GO cells (knight's moves never cross
        NO-GO).
    elevation : 2-D float array, optional
        Ground height per cell (m): every move is then ``sqrt(s**2 + dz**2)`` long
        (slope-true distance, :mod:`.slope`), ``dz`` between its end cells; the bound
        stays the planar Euclidean one, which a 3-D length never undercuts.

    Raises
    ------
    NoRoute
        If an endpoint is NO-GO or ``dest`` cannot be reached from ``start``.

    Examples
    --------
    >>> from service.engine.grid import grid_from_slowness
    >>> found = find_path16(grid_from_slowness(np.ones((2, 3))), (0, 0), (1, 2), (1.0, 1.0),
    ...                     False)
    >>> found.cells.tolist(), round(found.cost, 6)
    ([[0, 0], [1, 2]], 2.236068)
    """
    rows, cols = grid.shape
    lut, codes = grid.lut, grid.codes
    if elevation is None:
        heights = np.zeros((0, 0), dtype=np.float32)
    elif elevation.shape != grid.shape:
        raise ValueError(f"elevation shape {elevation.shape} is not the grid's {grid.shape}")
    else:
        heights = elevation
    if np.isinf(lut[codes[start]]) or np.isinf(lut[codes[dest]]):
        raise NoRoute(
            f"no route from cell {tuple(start)} to cell {tuple(dest)}: an endpoint is NO-GO"
        )
    cost, expanded, ids = _astar16(
        codes,
        lut,
        heights,
        int(start[0]) * cols + int(start[1]),
        int(dest[0]) * cols + int(dest[1]),
        float(sampling[0]),
        float(sampling[1]),
        bool(corner_cutting),
        grid.min_slowness,
    )
    if ids.size == 0:
        raise NoRoute(
            f"no route from cell {tuple(start)} to cell {tuple(dest)}: it is closed off by NO-GO"
        )
    return PathResult(np.column_stack((ids // cols, ids % cols)), float(cost), int(expanded))


@numba.njit(cache=True, nogil=True, inline="always")
def _step_cost(codes, lut, ur, uc, k, su, sv, length, corner_cutting):  # pragma: no cover
    """Cost of move ``k`` from ``(ur, uc)`` (``inf`` if blocked); ``v`` is in the grid."""
    vr = ur + DR[k]
    vc = uc + DC[k]
    if k < 4:
        return length * (su + sv) / 2.0
    if k < 8:
        if not corner_cutting and lut[codes[ur, vc]] == np.inf and lut[codes[vr, uc]] == np.inf:
            return np.inf
        return length * (su + sv) / 2.0
    if DC[k] == 2 or DC[k] == -2:
        sc = DC[k] // 2
        s1 = lut[codes[ur, uc + sc]]
        s2 = lut[codes[vr, uc + sc]]
    else:
        sr = DR[k] // 2
        s1 = lut[codes[ur + sr, uc]]
        s2 = lut[codes[ur + sr, vc]]
    if s1 == np.inf or s2 == np.inf:
        return np.inf
    return length * (su + s1 + s2 + sv) / 4.0


@numba.njit(cache=True, nogil=True)
def _astar16(
    codes, lut, elev, start, dest, res_y, res_x, corner_cutting, hscale
):  # pragma: no cover - compiled
    rows, cols = codes.shape
    n = rows * cols
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int8)
    done = np.zeros(n, dtype=np.bool_)
    length = np.empty(16, dtype=np.float64)
    for k in range(16):
        length[k] = np.hypot(DR[k] * res_y, DC[k] * res_x)
    tr = dest // cols
    tc = dest - tr * cols
    hkey = np.empty(1024, dtype=np.float64)
    hnode = np.empty(1024, dtype=np.int32)
    g[start] = 0.0
    sr0 = start // cols
    push(
        hkey,
        hnode,
        0,
        np.hypot((sr0 - tr) * res_y, (start - sr0 * cols - tc) * res_x) * hscale,
        start,
    )
    size = 1
    expanded = 0
    while size > 0:
        u, _, size = pop(hkey, hnode, size)
        if done[u]:
            continue
        done[u] = True
        expanded += 1
        if u == dest:
            break
        ur = u // cols
        uc = u - ur * cols
        su = lut[codes[ur, uc]]
        if size + 16 > hkey.size:
            hkey, hnode = room(hkey, hnode, size + 16)
        for k in range(16):
            vr = ur + DR[k]
            vc = uc + DC[k]
            if vr < 0 or vr >= rows or vc < 0 or vc >= cols:
                continue
            v = vr * cols + vc
            if done[v]:
                continue
            sv = lut[codes[vr, vc]]
            if sv == np.inf:
                continue
            step = length[k]
            if elev.shape[0] > 0:
                dz = np.float64(elev[vr, vc]) - np.float64(elev[ur, uc])
                if dz == dz:  # NaN: an unknown height counts the move as level
                    step = np.sqrt(step * step + dz * dz)
            nd = g[u] + _step_cost(codes, lut, ur, uc, k, su, sv, step, corner_cutting)
            if nd >= g[v]:
                continue
            g[v] = nd
            parent[v] = k
            h = np.hypot((vr - tr) * res_y, (vc - tc) * res_x) * hscale
            push(hkey, hnode, size, nd + h, v)
            size += 1
    if not done[dest]:
        return np.inf, expanded, np.empty(0, dtype=np.int64)
    count = 1
    node = dest
    while node != start:
        k = parent[node]
        node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
        count += 1
    ids = np.empty(count, dtype=np.int64)
    node = dest
    for i in range(count - 1, -1, -1):
        ids[i] = node
        if i > 0:
            k = parent[node]
            node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
    return g[dest], expanded, ids
