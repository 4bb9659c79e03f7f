"""Straight segments between points of the grid, costed by the cells they cross.

Points are in *centre coordinates* ``(row, col)`` as floats: the centre of cell
``(r, c)`` is ``(r, c)`` and the cell covers ``[r - 1/2, r + 1/2) x [c - 1/2, c + 1/2)``
(so a point belongs to the cell ``floor(row + 1/2), floor(col + 1/2)``, the floor rule
of the map coordinates).

A segment ``p -> q`` is cut where it crosses the grid lines; each piece lies in one
cell (the one holding its midpoint) and costs its length in map units times that
cell's slowness. A crossing of a row line and a column line closer than
:data:`TOLERANCE` cells along the segment is one crossing of a grid vertex (so a point
computed a hair off a diagonal does not count a sliver of an orthogonal cell), and
pieces shorter than that are ignored. The segment is *blocked* if a piece lies in a
NO-GO cell or, without corner cutting, it passes a grid vertex diagonally between two
NO-GO cells. For a king's move between two centres this is the model's half/half rule
exactly; for a point on such a move, the two parts add up to the whole move's cost.
"""

from __future__ import annotations

import numba
import numpy as np

#: Crossings (and pieces) closer than this many cells along a segment are one.
TOLERANCE = 1e-9

#: A point closer than this many cells to a move's segment lies on it: a position a walk
#: returned, carried through map coordinates (a float's 1e-16 of ~6e6 m) and JSON, is
#: within ~2e-11 of its segment on 50 m cells and ~1e-9 on 1 m cells.
ON_SEGMENT = 1e-8

# Neighbour offsets of the 8-neighbour move set (the order of astar_kernel.DR/DC).
_DR = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_DC = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)


@numba.njit(cache=True, nogil=True)
def cell_of(pr, pc, rows, cols):  # pragma: no cover - compiled
    """The cell holding a point (clamped onto the grid, for points on its outer edge)."""
    r = min(max(int(np.floor(pr + 0.5)), 0), rows - 1)
    c = min(max(int(np.floor(pc + 0.5)), 0), cols - 1)
    return r, c


@numba.njit(cache=True, nogil=True)
def _crossings(p, q, d):  # pragma: no cover - compiled
    """Parameters ``t`` in (0, 1) where the coordinate goes through a half-integer."""
    if d == 0.0:
        return np.empty(0, dtype=np.float64)
    lo, hi = min(p, q), max(p, q)
    first = np.floor(lo - 0.5) + 1.0  # lines sit at k + 0.5; the first above lo - ...
    out = np.empty(int(hi - lo) + 2, dtype=np.float64)
    n = 0
    k = first
    while k + 0.5 <= hi:
        line = k + 0.5
        if line > lo:
            out[n] = (line - p) / d
            n += 1
        k += 1.0
    out = out[:n]
    if d < 0.0:
        out = out[::-1].copy()
    return out


@numba.njit(cache=True, nogil=True)
def pieces(pr, pc, qr, qc, rows, cols):  # pragma: no cover - compiled
    """The pieces of segment ``p -> q``: ``(t_end, row, col, vertex)`` per piece.

    ``t_end`` is where the piece ends (the first begins at 0, the last ends at 1);
    ``vertex`` is 1 when the piece begins at a grid vertex crossed diagonally.
    """
    dr, dc = qr - pr, qc - pc
    length = np.hypot(dr, dc)
    tr = _crossings(pr, qr, dr)
    tc = _crossings(pc, qc, dc)
    tol = TOLERANCE / length if length > 0.0 else 1.0
    n_max = tr.size + tc.size + 1
    t_end = np.empty(n_max, dtype=np.float64)
    vertex = np.zeros(n_max, dtype=np.int64)
    # Breakpoints in order, a row and a column crossing within ``tol`` merged.
    bt = np.empty(n_max, dtype=np.float64)
    bv = np.zeros(n_max, dtype=np.int64)
    nb = 0
    i = 0
    j = 0
    while i < tr.size or j < tc.size:
        if i < tr.size and j < tc.size and abs(tr[i] - tc[j]) <= tol:
            bt[nb] = min(tr[i], tc[j])
            bv[nb] = 1
            i += 1
            j += 1
        elif j >= tc.size or (i < tr.size and tr[i] < tc[j]):
            bt[nb] = tr[i]
            i += 1
        else:
            bt[nb] = tc[j]
            j += 1
        nb += 1
    n = 0
    t0 = 0.0
    v0 = 0
    out_r = np.empty(n_max, dtype=np.int64)
    out_c = np.empty(n_max, dtype=np.int64)
    for k in range(nb + 1):
        t1 = bt[k] if k < nb else 1.0
        if t1 - t0 > tol:
            mid = 0.5 * (t0 + t1)
            r, c = cell_of(pr + mid * dr, pc + mid * dc, rows, cols)
            t_end[n] = t1
            out_r[n] = r
            out_c[n] = c
            vertex[n] = v0
            n += 1
            t0 = t1
            v0 = 0
        if k < nb:
            v0 = v0 | bv[k]
    if n == 0 and length > 0.0:  # shorter than the tolerance: one piece, not none
        r, c = cell_of(pr + 0.5 * dr, pc + 0.5 * dc, rows, cols)
        out_r[0] = r
        out_c[0] = c
        vertex[0] = 0
        n = 1
    if n > 0:
        t_end[n - 1] = 1.0
    return t_end[:n], out_r[:n], out_c[:n], vertex[:n]


@numba.njit(cache=True, nogil=True)
def squeezed(r0, c0, r1, c1, codes, lut):  # pragma: no cover - compiled
    """Whether a step from cell ``(r0, c0)`` to the diagonal ``(r1, c1)`` passes
    between two NO-GO cells."""
    return r0 != r1 and c0 != c1 and lut[codes[r0, c1]] == np.inf and lut[codes[r1, c0]] == np.inf


@numba.njit(cache=True, nogil=True)
def segment_cost(pr, pc, qr, qc, codes, lut, res_y, res_x, corner_cutting):  # pragma: no cover
    """The cost of the straight segment ``p -> q`` (``inf`` if it is blocked)."""
    rows, cols = codes.shape
    dr, dc = qr - pr, qc - pc
    metres = np.hypot(dr * res_y, dc * res_x)
    if metres == 0.0:
        return 0.0
    if (
        pr == np.floor(pr)
        and pc == np.floor(pc)
        and qr == np.floor(qr)
        and qc == np.floor(qc)
        and abs(dr) <= 1.0
        and abs(dc) <= 1.0
    ):
        # A king's move between two centres: the search kernel's own formula, bit for bit.
        sa = lut[codes[int(pr), int(pc)]]
        sb = lut[codes[int(qr), int(qc)]]
        if sa == np.inf or sb == np.inf:
            return np.inf
        if not corner_cutting and squeezed(int(pr), int(pc), int(qr), int(qc), codes, lut):
            return np.inf
        return metres / 2.0 * (sa + sb)
    t_end, pr_, pc_, vertex = pieces(pr, pc, qr, qc, rows, cols)
    total = 0.0
    t0 = 0.0
    for k in range(t_end.size):
        s = lut[codes[pr_[k], pc_[k]]]
        if s == np.inf:
            return np.inf
        if k > 0 and vertex[k] and not corner_cutting:
            if squeezed(pr_[k - 1], pc_[k - 1], pr_[k], pc_[k], codes, lut):
                return np.inf
        total += (t_end[k] - t0) * metres * s
        t0 = t_end[k]
    if not corner_cutting:
        # An end on a grid corner belongs to its own cell (floor rule): leaving it into
        # the diagonal cell of its first piece (or arriving from that of its last) is a
        # diagonal move, squeezed between two NO-GO cells as any other.
        n = t_end.size
        ar, ac = cell_of(pr, pc, rows, cols)
        br, bc = cell_of(qr, qc, rows, cols)
        if squeezed(ar, ac, pr_[0], pc_[0], codes, lut):
            return np.inf
        if squeezed(pr_[n - 1], pc_[n - 1], br, bc, codes, lut):
            return np.inf
    return total


@numba.njit(cache=True, nogil=True)
def entries(pr, pc, codes, lut, res_y, res_x, corner_cutting):  # pragma: no cover - compiled
    """Where a point joins the 8-neighbour graph, each entry with the cost of the
    segment from the point (flat ids and costs; blocked segments left out).

    A point on a move's segment (:func:`segment_ends`) joins it at that segment's two
    ends, as a road router joins a point on a road to the road: re-planning from a
    position a walk returned continues the same route at the same remaining cost. Any
    other point joins its cell's centre and the centres of that cell's neighbours (and
    so does a point on a segment one of whose ends it cannot reach: a route runs on no
    such segment).
    """
    return entries_of_moves(pr, pc, codes, lut, res_y, res_x, corner_cutting, _DR, _DC)


@numba.njit(cache=True, nogil=True)
def entries_of_moves(pr, pc, codes, lut, res_y, res_x, corner_cutting, dr, dc):  # pragma: no cover
    """:func:`entries` for the move set ``(dr, dc)`` (16 neighbours: with knight's moves)."""
    rows, cols = codes.shape
    ids, costs = _on_segment(pr, pc, codes, lut, res_y, res_x, corner_cutting, dr, dc)
    if ids.size:
        return ids, costs
    ar, ac = cell_of(pr, pc, rows, cols)
    m = dr.size
    er = np.empty(m + 1, dtype=np.int64)
    ec = np.empty(m + 1, dtype=np.int64)
    n = 0
    for k in range(m + 1):
        r = ar if k == m else ar + dr[k]
        c = ac if k == m else ac + dc[k]
        if 0 <= r < rows and 0 <= c < cols:
            er[n] = r
            ec[n] = c
            n += 1
    return _costed(pr, pc, er[:n], ec[:n], codes, lut, res_y, res_x, corner_cutting)


@numba.njit(cache=True, nogil=True)
def joins_on_segment(pr, pc, codes, lut, res_y, res_x, corner_cutting, dr, dc):  # pragma: no cover
    """Whether the point joins the graph on a move's segment (see :func:`entries`): then
    its only entries are that segment's ends (a destination in a neighbouring cell is
    still joined straight, :func:`joins_directly`)."""
    ids, _ = _on_segment(pr, pc, codes, lut, res_y, res_x, corner_cutting, dr, dc)
    return ids.size > 0


@numba.njit(cache=True, nogil=True)
def _on_segment(pr, pc, codes, lut, res_y, res_x, corner_cutting, dr, dc):  # pragma: no cover
    """The ends of the segments the point lies on, costed; none unless it lies on one
    and can reach every end (a point on a segment into NO-GO, such as a unit stopped
    there, is on no route's segment: it joins as any other point does)."""
    rows = codes.shape[0]
    on_r, on_c = segment_ends(pr, pc, rows, codes.shape[1], dr, dc)
    ids, costs = _costed(pr, pc, on_r, on_c, codes, lut, res_y, res_x, corner_cutting)
    if ids.size < on_r.size:
        return ids[:0], costs[:0]
    return ids, costs


@numba.njit(cache=True, nogil=True)
def _costed(pr, pc, er, ec, codes, lut, res_y, res_x, corner_cutting):  # pragma: no cover
    """Flat ids and segment costs from the point to the centres ``(er, ec)``, blocked
    ones left out."""
    cols = codes.shape[1]
    ids = np.empty(er.size, dtype=np.int64)
    costs = np.empty(er.size, dtype=np.float64)
    n = 0
    for k in range(er.size):
        c = segment_cost(
            pr, pc, float(er[k]), float(ec[k]), codes, lut, res_y, res_x, corner_cutting
        )
        if c < np.inf:
            ids[n] = er[k] * cols + ec[k]
            costs[n] = c
            n += 1
    return ids[:n], costs[:n]


@numba.njit(cache=True, nogil=True)
def segment_ends(pr, pc, rows, cols, dr, dc):  # pragma: no cover - compiled
    """The centres ``(rows, cols)`` at the ends of the move segments a point lies on
    (within :data:`ON_SEGMENT` cells of, strictly between its ends); none for a point
    on no segment. Where segments cross (the middle of a square of centres) the point
    lies on both, and all their ends are returned."""
    ar, ac = cell_of(pr, pc, rows, cols)
    reach = 1
    for k in range(dr.size):
        reach = max(reach, abs(dr[k]), abs(dc[k]))
    out_r = np.empty(16, dtype=np.int64)
    out_c = np.empty(16, dtype=np.int64)
    n = 0
    for xr in range(ar - reach, ar + reach + 1):
        for xc in range(ac - reach, ac + reach + 1):
            if xr < 0 or xr >= rows or xc < 0 or xc >= cols:
                continue
            for k in range(dr.size):
                if dr[k] < 0 or (dr[k] == 0 and dc[k] < 0):
                    continue  # each segment once, from its upper (then left) end
                yr, yc = xr + dr[k], xc + dc[k]
                if yr >= rows or yc < 0 or yc >= cols:
                    continue
                vr, vc = float(dr[k]), float(dc[k])
                length2 = vr * vr + vc * vc
                ur, uc = pr - xr, pc - xc
                t = (ur * vr + uc * vc) / length2
                off = abs(ur * vc - uc * vr) / np.sqrt(length2)
                if off > ON_SEGMENT or t * np.sqrt(length2) <= ON_SEGMENT:
                    continue
                if (1.0 - t) * np.sqrt(length2) <= ON_SEGMENT or n + 2 > out_r.size:
                    continue
                n = _add(out_r, out_c, n, xr, xc)
                n = _add(out_r, out_c, n, yr, yc)
    return out_r[:n], out_c[:n]


@numba.njit(cache=True, nogil=True)
def _add(out_r, out_c, n, r, c):  # pragma: no cover - compiled
    for i in range(n):
        if out_r[i] == r and out_c[i] == c:
            return n
    out_r[n] = r
    out_c[n] = c
    return n + 1


def joins_directly(p, q, shape, dr=_DR, dc=_DC) -> bool:
    """Whether points ``p`` and ``q`` are also joined by the straight segment between
    them: when ``q``'s cell is ``p``'s or one of its neighbours in the move set
    ``(dr, dc)``. This holds for a point on a segment too (it joins the graph only at its
    segment's ends, but goes straight to a destination that near)."""
    rows, cols = shape
    a, b = cell_of(p[0], p[1], rows, cols), cell_of(q[0], q[1], rows, cols)
    d0, d1 = b[0] - a[0], b[1] - a[1]
    if d0 == 0 and d1 == 0:
        return True
    if dr is _DR and dc is _DC:  # the king's moves: every neighbour (the common case)
        return -1 <= d0 <= 1 and -1 <= d1 <= 1
    return bool(((dr == d0) & (dc == d1)).any())


def polyline_length(points: np.ndarray, sampling: tuple[float, float]) -> float:
    """Planar length in map units of a polyline in centre coordinates ``(n, 2)``."""
    d = np.diff(np.asarray(points, dtype=np.float64), axis=0)
    return float(np.hypot(d[:, 0] * sampling[0], d[:, 1] * sampling[1]).sum())


def polyline_cost(
    points: np.ndarray, codes: np.ndarray, lut: np.ndarray, sampling, corner_cutting: bool
) -> float:
    """Summed segment costs of a polyline in centre coordinates (``inf`` if blocked)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    res_y, res_x = float(sampling[0]), float(sampling[1])
    return float(_polyline_cost(pts, codes, lut, res_y, res_x, bool(corner_cutting)))


@numba.njit(cache=True, nogil=True)
def _polyline_cost(pts, codes, lut, res_y, res_x, corner_cutting):  # pragma: no cover
    total = 0.0
    for k in range(pts.shape[0] - 1):
        total += segment_cost(
            pts[k, 0],
            pts[k, 1],
            pts[k + 1, 0],
            pts[k + 1, 1],
            codes,
            lut,
            res_y,
            res_x,
            corner_cutting,
        )
    return total


def through_centres(start, cells: np.ndarray, dest) -> np.ndarray:
    """The polyline ``[start, centres of cells, dest]`` without repeated points."""
    pts = np.vstack(([start], np.asarray(cells, dtype=np.float64), [dest]))
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = (np.diff(pts, axis=0) != 0).any(axis=1)
    return pts[keep]
