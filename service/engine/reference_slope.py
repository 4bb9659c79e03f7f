"""Plain references for slope-true routes between points (:mod:`.surface`,
:mod:`.slope_points`), held equal to the compiled ones in tests.

Written from the model, not from the fast code: a piece's 3-D cost is integrated
*numerically* (adaptive Simpson on each part between the cells' edges and the integer
lines), the integrand being slowness times ``sqrt(M**2 + (dz/dt)**2)`` with ``dz/dt``
read off the ground at the sample point (the bilinear gradient of its patch, or the
slope of the move segment the piece runs along, found by trying every centre); the
graph is a heapq Dijkstra over ``"P"``, ``"Q"`` and the centres.
"""

from __future__ import annotations

import heapq
import math

from service.engine.reference_points import (
    cell_at,
    plain_pieces,
    plain_region,
    plain_segment_cost,
    plain_segment_ends,
)

ON_LINE = 1e-8
ALONG_SINE = 1e-6  # and parallel to it within this (sine of the angle)
_KING = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]
_KNIGHT = [(dr, dc) for dr in (-2, -1, 1, 2) for dc in (-2, -1, 1, 2) if abs(dr) != abs(dc)]


def _moves(neighbours):
    return _KING + (_KNIGHT if neighbours == 16 else [])


def _z(z, r, c) -> float:
    return float(z[r, c])


def move_line(p, q, shape, moves):
    """``(centre, move)`` of a line of centres a move apart that ``p -> q`` runs along
    somewhere: in the move's direction (within :data:`ALONG_SINE`) and within
    :data:`ON_LINE` cells of the line at some point of the piece; ``None`` if there is none.
    Every centre and move tried."""
    rows, cols = shape
    length = math.hypot(q[0] - p[0], q[1] - p[1])
    if length == 0:
        return None
    for dr, dc in moves:
        if dr < 0 or (dr == 0 and dc < 0):
            continue
        norm = math.hypot(dr, dc)
        if abs((q[0] - p[0]) * dc - (q[1] - p[1]) * dr) / (length * norm) > ALONG_SINE:
            continue
        for xr in range(rows):
            for xc in range(cols):
                a, b = (_offset(e, (xr, xc), (dr, dc)) for e in (p, q))
                if min(a, b) <= ON_LINE and max(a, b) >= -ON_LINE:
                    return (xr, xc), (dr, dc)
    return None


def _offset(point, centre, move) -> float:
    """Signed distance (cells) of ``point`` from the line ``centre + s * move``."""
    (xr, xc), (dr, dc) = centre, move
    return ((point[0] - xr) * dc - (point[1] - xc) * dr) / math.hypot(dr, dc)


def _band_params(p, q, line) -> list[float]:
    """Parameters where the piece enters or leaves the band of ``line`` (0 < t < 1)."""
    if line is None:
        return []
    (dr, dc) = line[1]
    a = _offset(p, *line)
    d = ((q[0] - p[0]) * dc - (q[1] - p[1]) * dr) / math.hypot(dr, dc)  # offset's change
    if d == 0:
        return []
    return [t for t in ((ON_LINE - a) / d, (-ON_LINE - a) / d) if 0 < t < 1]


def ground_rate(z, p, q, t, line, sampling) -> float:
    """``dz/dt`` at parameter ``t`` of the piece ``p -> q`` (metres per unit ``t``)."""
    rows, cols = z.shape
    r, c = p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])
    if line is not None and abs(_offset((r, c), *line)) <= ON_LINE:
        (xr, xc), (mr, mc) = line
        sigma = ((r - xr) * mr + (c - xc) * mc) / (mr * mr + mc * mc)
        j = math.floor(sigma)
        a = (xr + j * mr, xc + j * mc)
        b = (a[0] + mr, a[1] + mc)
        if all(0 <= e[0] < rows and 0 <= e[1] < cols for e in (a, b)):
            rise = _z(z, *b) - _z(z, *a)
            if math.isnan(rise):
                return 0.0
            dsigma = ((q[0] - p[0]) * mr + (q[1] - p[1]) * mc) / (mr * mr + mc * mc)
            return rise * dsigma
    # The bilinear surface, clamped to the lattice: a coordinate outside it does not move.
    inside_r, inside_c = 0.0 <= r <= rows - 1, 0.0 <= c <= cols - 1
    rr, cc = min(max(r, 0.0), rows - 1.0), min(max(c, 0.0), cols - 1.0)
    r0 = min(int(math.floor(rr)), max(rows - 2, 0))
    c0 = min(int(math.floor(cc)), max(cols - 2, 0))
    r1, c1 = min(r0 + 1, rows - 1), min(c0 + 1, cols - 1)
    u, v = rr - r0, cc - c0
    corners = [_z(z, r0, c0), _z(z, r1, c0), _z(z, r0, c1), _z(z, r1, c1)]
    if any(math.isnan(h) for h in corners):
        return 0.0
    z00, z10, z01, z11 = corners
    dz_du = (z10 - z00) * (1 - v) + (z11 - z01) * v
    dz_dv = (z01 - z00) * (1 - u) + (z11 - z10) * u
    return dz_du * (q[0] - p[0]) * inside_r + dz_dv * (q[1] - p[1]) * inside_c


def _simpson(f, a, b, fa, fm, fb, whole, depth):
    m = (a + b) / 2
    lm, rm = f((a + m) / 2), f((m + b) / 2)
    left = (m - a) / 6 * (fa + 4 * lm + fm)
    right = (b - m) / 6 * (fm + 4 * rm + fb)
    if depth > 40 or abs(left + right - whole) <= 1e-13 * max(abs(whole), 1e-300):
        return left + right + (left + right - whole) / 15
    return _simpson(f, a, m, fa, lm, fm, left, depth + 1) + _simpson(
        f, m, b, fm, rm, fb, right, depth + 1
    )


def integrate(f, a, b) -> float:
    """Adaptive Simpson of ``f`` over ``[a, b]`` (relative tolerance ~1e-13), starting
    from 8 panels so that a narrow bend is not missed."""
    total = 0.0
    for k in range(8):
        x0, x1 = a + (b - a) * k / 8, a + (b - a) * (k + 1) / 8
        f0, fm, f1 = f(x0), f((x0 + x1) / 2), f(x1)
        total += _simpson(f, x0, x1, f0, fm, f1, (x1 - x0) / 6 * (f0 + 4 * fm + f1), 0)
    return total


def _integer_params(a, b):
    if a == b:
        return []
    lo, hi = min(a, b), max(a, b)
    return [(k - a) / (b - a) for k in range(math.floor(lo) + 1, math.ceil(hi))]


def plain_piece(p, q, slowness, z, sampling, neighbours=8, weighted=True) -> float:
    """The piece's slope-true cost (``weighted``) or 3-D length, by quadrature; its
    caller checks it is not blocked (:func:`~.reference_points.plain_segment_cost`)."""
    metres = math.hypot((q[0] - p[0]) * sampling[0], (q[1] - p[1]) * sampling[1])
    if metres == 0:
        return 0.0
    line = move_line(p, q, z.shape, _moves(neighbours))
    cuts = _integer_params(p[0], q[0]) + _integer_params(p[1], q[1]) + _band_params(p, q, line)
    cuts = sorted(set(cuts))
    total = 0.0
    for t0, t1, cell, _ in plain_pieces(p, q, z.shape):
        s = slowness[cell] if weighted else 1.0
        if math.isinf(s):
            return math.inf
        marks = [t0] + [t for t in cuts if t0 < t < t1] + [t1]
        for a, b in zip(marks[:-1], marks[1:]):
            mid = (a + b) / 2
            # Each part lies on one patch (or move): its rate is read at the part's middle
            # only for which patch; the integrand itself is evaluated at every sample.
            tag = _part_of(p, q, mid, cuts)

            def f(t, tag=tag):
                tt = min(max(t, tag[0]), tag[1]) if tag else t
                return math.hypot(metres, ground_rate(z, p, q, tt, line, sampling))

            total += s * integrate(f, a, b)
    return total


def _part_of(p, q, mid, cuts):
    """The parameter range of the part holding ``mid`` (samples on its ends are read just
    inside it, so a gradient jump at a line or band edge is not averaged)."""
    marks = sorted(set([0.0, 1.0, *cuts]))
    for a, b in zip(marks[:-1], marks[1:]):
        if a <= mid <= b:
            eps = (b - a) * 1e-12
            return (a + eps, b - eps)
    return None


def _move_cost(u, v, slowness, z, sampling, corner_cutting):
    planar = plain_segment_cost(u, v, slowness, sampling, corner_cutting)
    if math.isinf(planar):
        return math.inf
    s = math.hypot((v[0] - u[0]) * sampling[0], (v[1] - u[1]) * sampling[1])
    rise = _z(z, *v) - _z(z, *u)
    rise = 0.0 if math.isnan(rise) else rise
    return planar * math.sqrt(s * s + rise * rise) / s


def reference_slope_route(
    slowness, z, p, q, sampling=(1.0, 1.0), corner_cutting=False, neighbours=8
) -> float:
    """Cost of the cheapest slope-true path from point ``p`` to point ``q`` (``inf`` if
    none): a Dijkstra over the centres and the two points with the join rules."""
    rows, cols = slowness.shape
    moves = _moves(neighbours)
    a, b = cell_at(p[0], p[1], slowness.shape), cell_at(q[0], q[1], slowness.shape)

    def around(cell):
        out = [cell]
        for dr, dc in moves:
            r, c = cell[0] + dr, cell[1] + dc
            if 0 <= r < rows and 0 <= c < cols:
                out.append((r, c))
        return out

    def piece(u, v):
        if math.isinf(plain_segment_cost(u, v, slowness, sampling, corner_cutting)):
            return math.inf
        return plain_piece(u, v, slowness, z, sampling, neighbours)

    def joins(point, cell):
        if point == (float(cell[0]), float(cell[1])):
            return [cell]
        ends = plain_segment_ends(point, moves, slowness.shape)
        if ends and all(math.isfinite(piece(point, e)) for e in ends):
            return ends
        return around(cell)

    if math.isinf(slowness[a]) or math.isinf(slowness[b]):
        return math.inf
    if b not in plain_region(slowness, a, corner_cutting):
        return math.inf
    p_joins, q_joins = joins(p, a), joins(q, b)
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
            steps = [(e, piece(p, e)) for e in p_joins]
            if b in around(a):
                steps.append(("Q", piece(p, q)))
        else:
            if math.isinf(slowness[u]):
                continue
            steps = [
                (v, _move_cost(u, v, slowness, z, sampling, corner_cutting)) for v in around(u)[1:]
            ]
            if u in q_joins:
                steps.append(("Q", piece(u, q)))
        for v, w in steps:
            nd = d + w
            if nd < best.get(v, math.inf):
                best[v] = nd
                count += 1
                heapq.heappush(queue, (nd, count, v))
    return math.inf


def reference_slope_length(points, z, sampling, neighbours=8) -> float:
    """3-D length of a polyline over the ground, by quadrature."""
    total = 0.0
    for u, v in zip(points[:-1], points[1:]):
        u, v = (float(u[0]), float(u[1])), (float(v[0]), float(v[1]))
        total += plain_piece(u, v, None, z, sampling, neighbours, weighted=False)
    return total
