"""Plain references the fast paths are held equal to in tests and benchmarks.

Slow by design: a heapq Dijkstra over the same graph as :mod:`route`, and a plain
loop of the time-step walk exactly as DESIGN.md states it.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

_MOVES = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]


def reference_least_cost(slowness, start, dest, sampling=(1.0, 1.0), corner_cutting=False):
    """Cost of the cheapest path (``inf`` if unreachable), by textbook Dijkstra."""
    rows, cols = slowness.shape
    res_y, res_x = sampling
    best = {start: 0.0}
    queue = [(0.0, start)]
    done = set()
    while queue:
        d, (r, c) = heapq.heappop(queue)
        if (r, c) in done:
            continue
        if (r, c) == dest:
            return d
        done.add((r, c))
        for dr, dc in _MOVES:
            vr, vc = r + dr, c + dc
            if not (0 <= vr < rows and 0 <= vc < cols) or math.isinf(slowness[vr, vc]):
                continue
            if dr and dc and not corner_cutting:
                if math.isinf(slowness[r, vc]) and math.isinf(slowness[vr, c]):
                    continue
            s = math.hypot(dr * res_y, dc * res_x)
            nd = d + s * (slowness[r, c] + slowness[vr, vc]) / 2.0
            if nd < best.get((vr, vc), math.inf):
                best[(vr, vc)] = nd
                heapq.heappush(queue, (nd, (vr, vc)))
    return math.inf


def path_cost(cells, slowness, sampling=(1.0, 1.0)):
    """Summed step costs of a given cell path."""
    total = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:]):
        s = math.hypot((r1 - r0) * sampling[0], (c1 - c0) * sampling[1])
        total += s * (slowness[r0, c0] + slowness[r1, c1]) / 2.0
    return total


def reference_time_step(cells, slowness, sampling, vmax, time_step, corner_cutting=False):
    """``(distance, time_used, blocked, reached)`` by walking the path step by step."""
    cells = [tuple(int(v) for v in cell) for cell in cells]
    r0, c0 = cells[0]
    if math.isinf(slowness[r0, c0]):
        return 0.0, time_step, True, False
    distance, clock = 0.0, 0.0
    for (ra, ca), (rb, cb) in zip(cells[:-1], cells[1:]):
        half = math.hypot((rb - ra) * sampling[0], (cb - ca) * sampling[1]) / 2.0
        squeeze = (
            ra != rb
            and ca != cb
            and not corner_cutting
            and math.isinf(slowness[rb, ca])
            and math.isinf(slowness[ra, cb])
        )
        into_no_go = math.isinf(slowness[rb, cb]) or squeeze
        for speed in (vmax / slowness[ra, ca], None if into_no_go else vmax / slowness[rb, cb]):
            if speed is None:
                return distance, time_step, True, False
            need = half / speed
            if clock + need > time_step:
                return distance + (time_step - clock) * speed, time_step, False, False
            clock += need
            distance += half
    return distance, clock, False, True


def reference_rdp(points, epsilon):
    """Indices Ramer–Douglas–Peucker keeps, by the textbook recursion."""
    n = len(points)
    if n <= 2:
        return list(range(n))

    def distance(p, a, b):
        (px, py), (ax, ay), (bx, by) = p, a, b
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy
        t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / length2))
        return math.hypot(px - (ax + t * dx), py - (ay + t * dy))

    def keep(i, j):
        if j - i < 2:
            return []
        far, k = max((distance(points[m], points[i], points[j]), m) for m in range(i + 1, j))
        if far <= epsilon:
            return []
        return keep(i, k) + [k] + keep(k, j)

    return [0, *keep(0, n - 1), n - 1]


_KNIGHT_MOVES = [(-1, -2), (-1, 2), (1, -2), (1, 2), (-2, -1), (-2, 1), (2, -1), (2, 1)]


def _pieces(ra, ca, rb, cb):
    """The cells a step's segment runs through, in order (each for an equal share)."""
    if abs(rb - ra) <= 1 and abs(cb - ca) <= 1:
        return [(ra, ca), (rb, cb)]
    if abs(cb - ca) == 2:
        mid = ca + (cb - ca) // 2
        return [(ra, ca), (ra, mid), (rb, mid), (rb, cb)]
    mid = ra + (rb - ra) // 2
    return [(ra, ca), (mid, ca), (mid, cb), (rb, cb)]


def _length(ra, ca, rb, cb, sampling, elevation):
    """Centre-to-centre length of a step: planar, or 3-D over ``elevation`` (NaN: level)."""
    planar = math.hypot((rb - ra) * sampling[0], (cb - ca) * sampling[1])
    if elevation is None:
        return planar
    rise = float(elevation[rb, cb]) - float(elevation[ra, ca])
    rise = 0.0 if math.isnan(rise) else rise
    return math.sqrt(planar * planar + rise * rise)


def _dijkstra(slowness, sources, sampling, corner_cutting, moves, dest=None, elevation=None):
    """Settled costs ``{cell: cost}`` from the sources (stopping once ``dest`` settles).

    A step costs its length (3-D with ``elevation``) times the mean slowness of the cells
    its segment crosses (:func:`_pieces`), and is impossible if one of them is NO-GO.
    """
    rows, cols = slowness.shape
    best, queue, done = {}, [], {}
    for cell in sources:
        if not math.isinf(slowness[cell]):
            best[tuple(cell)] = 0.0
            queue.append((0.0, tuple(cell)))
    heapq.heapify(queue)
    while queue:
        d, (r, c) = heapq.heappop(queue)
        if (r, c) in done:
            continue
        done[(r, c)] = d
        if (r, c) == dest:
            break
        for dr, dc in moves:
            vr, vc = r + dr, c + dc
            if not (0 <= vr < rows and 0 <= vc < cols):
                continue
            cells = _pieces(r, c, vr, vc)
            if any(math.isinf(slowness[p]) for p in cells):
                continue
            if len(cells) == 2 and dr and dc and not corner_cutting:
                if math.isinf(slowness[r, vc]) and math.isinf(slowness[vr, c]):
                    continue
            length = _length(r, c, vr, vc, sampling, elevation)
            nd = d + length * sum(slowness[p] for p in cells) / len(cells)
            if nd < best.get((vr, vc), math.inf):
                best[(vr, vc)] = nd
                heapq.heappush(queue, (nd, (vr, vc)))
    return done


def reference_route_cost(
    slowness, start, dest, sampling=(1.0, 1.0), corner_cutting=False, neighbours=8, elevation=None
):
    """Cost of the cheapest path in any graph the service offers (``inf`` if none).

    ``neighbours`` 8 (king's moves) or 16 (also knight's moves); ``elevation`` makes step
    lengths 3-D. The one plain reference every route-like answer is held to.
    """
    moves = _MOVES + (_KNIGHT_MOVES if neighbours == 16 else [])
    done = _dijkstra(
        slowness, [tuple(start)], sampling, corner_cutting, moves, tuple(dest), elevation
    )
    return done.get(tuple(dest), math.inf)


def reference_path_cost(cells, slowness, sampling=(1.0, 1.0), elevation=None):
    """Summed step costs of a given cell path (king's or knight's steps), plain loops."""
    total = 0.0
    for (ra, ca), (rb, cb) in zip(cells[:-1], cells[1:]):
        ra, ca, rb, cb = int(ra), int(ca), int(rb), int(cb)
        pieces = _pieces(ra, ca, rb, cb)
        length = _length(ra, ca, rb, cb, sampling, elevation)
        total += length * sum(slowness[p] for p in pieces) / len(pieces)
    return total


def reference_cost_distance(
    slowness, sources, sampling=(1.0, 1.0), corner_cutting=False, neighbours=8, elevation=None
):
    """Accumulated cost from the nearest source to every cell (``inf`` if unreachable),
    as nested lists."""
    moves = _MOVES + (_KNIGHT_MOVES if neighbours == 16 else [])
    done = _dijkstra(slowness, sources, sampling, corner_cutting, moves, None, elevation)
    rows, cols = slowness.shape
    return [[done.get((r, c), math.inf) for c in range(cols)] for r in range(rows)]


def reference_least_cost16(
    slowness, start, dest, sampling=(1.0, 1.0), corner_cutting=False, elevation=None
):
    """Cost of the cheapest 16-neighbour path (king's and knight's moves), by Dijkstra.

    A knight's move costs its length times the mean slowness of the four cells its
    segment crosses, and is impossible if any of them is NO-GO.
    """
    return reference_route_cost(slowness, start, dest, sampling, corner_cutting, 16, elevation)


def reference_least_cost_3d(
    slowness, elevation, start, dest, sampling=(1.0, 1.0), corner_cutting=False
):
    """Cost of the cheapest 8-neighbour path with 3-D step lengths (``inf`` if none)."""
    return reference_route_cost(slowness, start, dest, sampling, corner_cutting, 8, elevation)


def reference_time_step16(
    cells, slowness, sampling, vmax, time_step, corner_cutting=False, elevation=None
):
    """:func:`reference_time_step` for paths that may hold knight's moves: each step is
    walked in equal pieces through the cells its segment crosses (two, or four), its
    length 3-D with ``elevation``."""
    cells = [tuple(int(v) for v in cell) for cell in cells]
    if math.isinf(slowness[cells[0]]):
        return 0.0, time_step, True, False
    distance, clock = 0.0, 0.0
    for (ra, ca), (rb, cb) in zip(cells[:-1], cells[1:]):
        pieces = _pieces(ra, ca, rb, cb)
        part = _length(ra, ca, rb, cb, sampling, elevation) / len(pieces)
        squeeze = (
            len(pieces) == 2
            and ra != rb
            and ca != cb
            and not corner_cutting
            and math.isinf(slowness[rb, ca])
            and math.isinf(slowness[ra, cb])
        )
        for i, cell in enumerate(pieces):
            if math.isinf(slowness[cell]) or (squeeze and i == 1):
                return distance, time_step, True, False
            speed = vmax / slowness[cell]
            need = part / speed
            if clock + need > time_step:
                return distance + (time_step - clock) * speed, time_step, False, False
            clock += need
            distance += part
    return distance, clock, False, True


def reference_objective_slowness(slowness, time, terms):
    """The slowness an objective searches: ``slowness * (time + sum w * values)`` per cell,
    by plain loops (``terms``: ``(weight, values)`` pairs; NO-GO stays ``inf``). The
    plain reference Dijkstras on it give the objective's optimum."""
    rows, cols = slowness.shape
    out = np.full((rows, cols), np.inf)
    for r in range(rows):
        for c in range(cols):
            s = float(slowness[r, c])
            if math.isinf(s):
                continue
            m = float(time)
            for weight, values in terms:
                m += float(weight) * float(values[r, c])
            out[r, c] = s * m
    return out
