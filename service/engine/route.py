"""Least-cost path over the 8-connected cell graph (compiled Dijkstra).

The cost of a step ``i -> j`` of length ``s`` is ``s * (slowness_i + slowness_j) / 2``
(scikit-image ``MCP_Geometric`` on ``slowness`` with ``sampling=(res_y, res_x)``); a
path's cost is the sum over its steps, in GO-equivalent metres. By default a diagonal
step whose two orthogonal neighbours are both NO-GO is forbidden; with
``corner_cutting=True`` it is allowed and the cost equals that of
``skimage.graph.route_through_array(..., fully_connected=True, geometric=True)``.
"""

from __future__ import annotations

import numba
import numpy as np

from service.errors import NoRoute

# Neighbour offsets; the first four are orthogonal, the rest diagonal.
_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


def least_cost_path(
    slowness: np.ndarray,
    start: tuple[int, int],
    dest: tuple[int, int],
    sampling: tuple[float, float] = (1.0, 1.0),
    corner_cutting: bool = False,
) -> tuple[np.ndarray, float]:
    """The cheapest path from ``start`` to ``dest`` and its cost.

    Parameters
    ----------
    slowness : 2-D float64 array
        ``1 / (1 - r)`` per cell; ``inf`` marks NO-GO.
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
    slow = np.ascontiguousarray(slowness, dtype=np.float64)
    rows, cols = slow.shape
    s_id = start[0] * cols + start[1]
    d_id = dest[0] * cols + dest[1]
    parent = np.full(rows * cols, -1, dtype=np.int8)
    cost = _dijkstra(slow, s_id, d_id, float(sampling[0]), float(sampling[1]),
                     bool(corner_cutting), parent)
    if not np.isfinite(cost):
        raise NoRoute(f"no route from cell {start} to cell {dest}: it is closed off by NO-GO")
    return _walk_back(parent, d_id, cols), float(cost)


def _walk_back(parent: np.ndarray, d_id: int, cols: int) -> np.ndarray:
    ids = _trace(parent, d_id, cols, _DR, _DC)
    return np.column_stack((ids // cols, ids % cols)).astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _trace(parent, d_id, cols, dr, dc):  # pragma: no cover - compiled
    n = 0
    node = d_id
    while parent[node] >= 0:
        k = parent[node]
        node = (node // cols - dr[k]) * cols + (node % cols - dc[k])
        n += 1
    out = np.empty(n + 1, dtype=np.int64)
    node = d_id
    for i in range(n, -1, -1):
        out[i] = node
        if i > 0:
            k = parent[node]
            node = (node // cols - dr[k]) * cols + (node % cols - dc[k])
    return out


@numba.njit(cache=True, nogil=True)
def _dijkstra(slow, s_id, d_id, res_y, res_x, corner_cutting, parent):  # pragma: no cover
    rows, cols = slow.shape
    flat = slow.ravel()
    n = rows * cols
    dist = np.full(n, np.inf)
    # Indexed binary heap: heap[i] = node, where[node] = i (-1 never seen, -2 settled).
    heap = np.empty(n, dtype=np.int32)
    key = np.empty(n, dtype=np.float64)
    where = np.full(n, -1, dtype=np.int32)
    step = np.empty(8, dtype=np.float64)
    for k in range(8):
        step[k] = np.hypot(_DR[k] * res_y, _DC[k] * res_x) / 2.0
    dist[s_id] = 0.0
    size = 1
    heap[0] = s_id
    key[0] = 0.0
    where[s_id] = 0
    while size > 0:
        u = heap[0]
        du = key[0]
        size -= 1
        where[u] = -2
        if size > 0:
            _sift_down(heap, key, where, size, heap[size], key[size])
        if u == d_id:
            return du
        ur = u // cols
        uc = u - ur * cols
        su = flat[u]
        for k in range(8):
            vr = ur + _DR[k]
            vc = uc + _DC[k]
            if vr < 0 or vr >= rows or vc < 0 or vc >= cols:
                continue
            v = vr * cols + vc
            if where[v] == -2:
                continue
            sv = flat[v]
            if sv == np.inf:
                continue
            if k >= 4 and not corner_cutting:
                if flat[ur * cols + vc] == np.inf and flat[vr * cols + uc] == np.inf:
                    continue
            nd = du + step[k] * (su + sv)
            if nd < dist[v]:
                dist[v] = nd
                parent[v] = k
                i = where[v]
                if i < 0:
                    i = size
                    size += 1
                _sift_up(heap, key, where, i, v, nd)
    return np.inf


@numba.njit(cache=True, nogil=True, inline="always")
def _sift_up(heap, key, where, i, node, value):  # pragma: no cover
    while i > 0:
        p = (i - 1) >> 1
        if key[p] <= value:
            break
        heap[i] = heap[p]
        key[i] = key[p]
        where[heap[i]] = i
        i = p
    heap[i] = node
    key[i] = value
    where[node] = i


@numba.njit(cache=True, nogil=True, inline="always")
def _sift_down(heap, key, where, size, node, value):  # pragma: no cover
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and key[c + 1] < key[c]:
            c += 1
        if key[c] >= value:
            break
        heap[i] = heap[c]
        key[i] = key[c]
        where[heap[i]] = i
        i = c
    heap[i] = node
    key[i] = value
    where[node] = i


def path_length(cells: np.ndarray, sampling: tuple[float, float]) -> float:
    """Centre-to-centre length of a cell path in map units."""
    d = np.diff(cells, axis=0).astype(np.float64)
    return float(np.hypot(d[:, 0] * sampling[0], d[:, 1] * sampling[1]).sum())


def warm_up() -> None:
    """Compile (or load from cache) the kernels so the first request is not slow."""
    least_cost_path(np.ones((3, 3)), (0, 0), (2, 2))
