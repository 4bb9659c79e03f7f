"""Plain references for paths between exact points (:mod:`.segments`, :mod:`.points`,
:mod:`.walk`), held equal to the compiled ones in tests.

Slow by design and written from the model, not from the fast code: a segment is cut by
stepping through its row-line and column-line crossings in order (plain arithmetic),
the graph is searched by a textbook heapq Dijkstra over ``"P"``, ``"Q"`` and the cell
centres, and the walk is a plain loop over the cut pieces.
"""

from __future__ import annotations

import heapq
import math

TOL = 1e-9  # cells: crossings this close are one vertex crossing; shorter pieces vanish
STOP_SHORT_M = 0.001
_MOVES = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]
_KNIGHT = [(dr, dc) for dr in (-2, -1, 1, 2) for dc in (-2, -1, 1, 2) if abs(dr) != abs(dc)]


def _line_params(a: float, b: float) -> list[float]:
    """Parameters where ``a + t (b - a)`` passes a half-integer, 0 < t <= 1, in order."""
    a, b = float(a), float(b)
    if abs(b - a) < 1e-300:  # (a denormal move crosses nothing, and would overflow)
        return []
    out = []
    step = 1 if b > a else -1
    k = math.floor(a + 0.5) if step > 0 else math.ceil(a - 0.5)
    while True:
        line = k + 0.5 if step > 0 else k - 0.5
        t = (line - a) / (b - a)
        if t > 1.0:
            break
        if t > 0.0:
            out.append(t)
        k += step
    return out


def cell_at(r: float, c: float, shape) -> tuple[int, int]:
    rows, cols = shape
    return (min(max(math.floor(r + 0.5), 0), rows - 1), min(max(math.floor(c + 0.5), 0), cols - 1))


def plain_pieces(p, q, shape):
    """``[(t0, t1, cell, vertex)]``: the pieces of ``p -> q`` (``vertex``: the piece
    begins at a grid vertex crossed diagonally)."""
    length = math.hypot(q[0] - p[0], q[1] - p[1])
    if length == 0:
        return []
    tol = TOL / length
    rows_t = _line_params(p[0], q[0])
    cols_t = _line_params(p[1], q[1])
    marks = []  # (t, is_vertex)
    i = j = 0
    while i < len(rows_t) or j < len(cols_t):
        if i < len(rows_t) and j < len(cols_t) and abs(rows_t[i] - cols_t[j]) <= tol:
            marks.append((min(rows_t[i], cols_t[j]), True))
            i += 1
            j += 1
        elif j >= len(cols_t) or (i < len(rows_t) and rows_t[i] < cols_t[j]):
            marks.append((rows_t[i], False))
            i += 1
        else:
            marks.append((cols_t[j], False))
            j += 1
    marks.append((1.0, False))
    out = []
    t0, pending = 0.0, False
    for t1, vertex in marks:
        if t1 - t0 > tol:
            mid = (t0 + t1) / 2
            cell = cell_at(p[0] + mid * (q[0] - p[0]), p[1] + mid * (q[1] - p[1]), shape)
            out.append([t0, t1, cell, pending])
            t0, pending = t1, False
        pending = pending or vertex
    if not out:  # shorter than the tolerance: one piece
        mid = cell_at((p[0] + q[0]) / 2, (p[1] + q[1]) / 2, shape)
        out = [[0.0, 1.0, mid, False]]
    out[-1][1] = 1.0
    return [tuple(x) for x in out]


def _squeeze(a, b, slowness) -> bool:
    return (
        a[0] != b[0]
        and a[1] != b[1]
        and math.isinf(slowness[a[0], b[1]])
        and math.isinf(slowness[b[0], a[1]])
    )


def plain_segment_cost(p, q, slowness, sampling, corner_cutting=False) -> float:
    """The cost of segment ``p -> q`` (``inf`` if it crosses NO-GO or squeezes)."""
    metres = math.hypot((q[0] - p[0]) * sampling[0], (q[1] - p[1]) * sampling[1])
    total, prev = 0.0, None
    for t0, t1, cell, vertex in plain_pieces(p, q, slowness.shape):
        s = slowness[cell]
        if math.isinf(s):
            return math.inf
        if vertex and prev is not None and not corner_cutting and _squeeze(prev, cell, slowness):
            return math.inf
        total += (t1 - t0) * metres * s
        prev = cell
    if not corner_cutting and prev is not None:  # an end on a corner leaves/enters its cell
        first = next(iter(plain_pieces(p, q, slowness.shape)))[2]
        for own, piece in (
            (cell_at(p[0], p[1], slowness.shape), first),
            (cell_at(q[0], q[1], slowness.shape), prev),
        ):
            if own[0] != piece[0] and own[1] != piece[1] and _squeeze(own, piece, slowness):
                return math.inf
    return total


def _on(point, x, y, tolerance=1e-8) -> bool:
    """Whether ``point`` lies on the segment ``x - y`` strictly between its ends."""
    dr, dc = y[0] - x[0], y[1] - x[1]
    length = math.hypot(dr, dc)
    along = ((point[0] - x[0]) * dr + (point[1] - x[1]) * dc) / length
    off = abs((point[0] - x[0]) * dc - (point[1] - x[1]) * dr) / length
    return off <= tolerance and tolerance < along < length - tolerance


def plain_segment_ends(point, moves, shape, tolerance=1e-8) -> list[tuple[int, int]]:
    """The centres at the ends of every move segment ``point`` lies on (closer than
    ``tolerance`` cells, strictly between the ends), found by trying every centre."""
    rows, cols = shape
    out: list[tuple[int, int]] = []
    for xr in range(rows):
        for xc in range(cols):
            for dr, dc in moves:
                yr, yc = xr + dr, xc + dc
                if 0 <= yr < rows and 0 <= yc < cols and _on(point, (xr, xc), (yr, yc), tolerance):
                    out += [e for e in ((xr, xc), (yr, yc)) if e not in out]
    return out


def plain_region(slowness, cell, corner_cutting=False) -> set[tuple[int, int]]:
    """The passable cells connected to ``cell``: through edges, or also through corners
    with corner cutting (a flood fill)."""
    rows, cols = slowness.shape
    steps = _MOVES if corner_cutting else _MOVES[:4]
    seen, todo = {cell}, [cell]
    while todo:
        r, c = todo.pop()
        for dr, dc in steps:
            n = (r + dr, c + dc)
            if 0 <= n[0] < rows and 0 <= n[1] < cols and n not in seen:
                if math.isfinite(slowness[n]):
                    seen.add(n)
                    todo.append(n)
    return seen


def reference_point_route(slowness, p, q, sampling=(1.0, 1.0), corner_cutting=False, neighbours=8):
    """Cost of the cheapest path from point ``p`` to point ``q`` (``inf`` if none), with
    king's moves (``neighbours`` 8) or also knight's (16)."""
    rows, cols = slowness.shape
    moves = _MOVES + (_KNIGHT if neighbours == 16 else [])
    a, b = cell_at(p[0], p[1], slowness.shape), cell_at(q[0], q[1], slowness.shape)

    def around(cell):
        out = [cell]
        for dr, dc in moves:
            r, c = cell[0] + dr, cell[1] + dc
            if 0 <= r < rows and 0 <= c < cols:
                out.append((r, c))
        return out

    def cost(u, v):
        return plain_segment_cost(u, v, slowness, sampling, corner_cutting)

    def joins(point, cell):
        # On a move's segment: its ends (if all can be reached), else the cell's 3 x 3.
        ends = plain_segment_ends(point, moves, slowness.shape)
        if ends and all(math.isfinite(cost(point, e)) for e in ends):
            return ends, True
        return around(cell), False

    # A point belongs to the cell holding it (floor rule): that cell must be passable and
    # the two cells in one region, even for a point on an edge or corner another
    # region's cell touches.
    if math.isinf(slowness[a]) or math.isinf(slowness[b]):
        return math.inf
    if b not in plain_region(slowness, a, corner_cutting):
        return math.inf
    (p_joins, _), (q_joins, _) = joins(p, a), joins(q, b)
    direct = b in around(a)  # straight to a destination that near, even from a segment

    best = {"P": 0.0}
    queue = [(0.0, 0, "P")]
    done = set()
    count = 1
    while queue:
        d, _, u = heapq.heappop(queue)
        if u in done:
            continue
        if u == "Q":
            return d
        done.add(u)
        if u == "P":
            steps = [(e, cost(p, e)) for e in p_joins]
            if direct:
                steps.append(("Q", cost(p, q)))
        else:
            steps = [(v, cost(u, v)) for v in around(u)[1:]]
            if u in q_joins:
                steps.append(("Q", cost(u, q)))
        if math.isinf(slowness[u] if u != "P" else 0.0):
            continue
        for v, w in steps:
            nd = d + w
            if nd < best.get(v, math.inf):
                best[v] = nd
                count += 1
                heapq.heappush(queue, (nd, count, v))
    return math.inf


def reference_walk(points, slowness, sampling, vmax, time_step, corner_cutting=False):
    """``(distance, time used, position, blocked, reached)`` along a polyline."""
    start = cell_at(points[0][0], points[0][1], slowness.shape)
    if math.isinf(slowness[start]):
        return 0.0, time_step, tuple(points[0]), True, False
    clock = distance = last = 0.0
    prev, back = start, (0.0, 0.0)
    for p, q in zip(points[:-1], points[1:]):
        metres = math.hypot((q[0] - p[0]) * sampling[0], (q[1] - p[1]) * sampling[1])
        if metres == 0:
            continue
        for t0, t1, cell, vertex in plain_pieces(p, q, slowness.shape):
            s = slowness[cell]
            # (the first piece too: a start on a grid corner leaves its own cell, and
            # into the diagonal one that is a diagonal move)
            turn = vertex or prev == start
            if math.isinf(s) or (turn and not corner_cutting and _squeeze(prev, cell, slowness)):
                off = min(STOP_SHORT_M, last / 2)
                if t0 * metres >= off:
                    t = t0 - off / metres
                    pos = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
                else:
                    pos = (p[0] - off * back[0], p[1] - off * back[1])
                return distance - off, time_step, pos, True, False
            part = (t1 - t0) * metres
            need = part * s / vmax
            if clock + need > time_step:
                f = (time_step - clock) / need
                t = t0 + f * (t1 - t0)
                pos = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
                return distance + f * part, time_step, pos, False, False
            clock += need
            distance += part
            last, prev = part, cell
        back = ((q[0] - p[0]) / metres, (q[1] - p[1]) / metres)
    end = points[-1]
    own = cell_at(end[0], end[1], slowness.shape)
    if math.isinf(slowness[own]) or (  # on a NO-GO edge, or a corner entered squeezed
        not corner_cutting and _squeeze(prev, own, slowness)
    ):
        off = min(STOP_SHORT_M, last / 2)
        return (
            distance - off,
            time_step,
            (end[0] - off * back[0], end[1] - off * back[1]),
            True,
            False,
        )
    return distance, clock, tuple(end), False, True
