"""The ground a slope-true route walks on: straight along moves, bilinear elsewhere.

Heights are known at the cell centres (centre coordinates, :mod:`.segments`). A straight
piece ``p -> q`` of a route runs over this ground:

* **along a move** (a stretch of the piece that lies on the segment between two centres
  a move apart, both in the grid; within :data:`~.segments.ON_SEGMENT` cells, in the
  move's direction within :data:`ALONG_SINE`): the
  straight line between the two centres' heights, so a centre-to-centre move is
  ``sqrt(s**2 + dz**2)`` long and a point part-way along it splits it in proportion;
* **elsewhere**: the bilinear surface through the centres' heights, clamped to the
  border centres outside the lattice of centres. A patch (the square between four
  centres) with an unknown (NaN) corner is level.

Split at the integer lines (where the patch changes), the height along a piece is a
quadratic ``z(t) = a t**2 + b t + c`` of its parameter ``t`` on each part, and the 3-D
length of a part has a closed form: ``integral sqrt(M**2 + (2 a t + b)**2) dt`` with
``w = (2 a t + b) / M`` is ``M (t1 - t0)`` times the mean of ``sqrt(1 + w**2)`` over the
part, ``(F(w1) - F(w0)) / (w1 - w0)`` with ``F(w) = (w sqrt(1 + w**2) + asinh w) / 2``,
evaluated without cancellation (:func:`mean_sqrt`). Because the ground of a piece does
not depend on where the piece starts, the 3-D length and cost of a piece are additive at
every point on it: the rest of a piece from a point reached on it is a piece of the same
ground.

Worked example (1 m cells, slowness 1): heights 0, 0 / 0, 4 at the centres
(0, 0), (0, 1) / (1, 0), (1, 1). The move (0, 0) -> (1, 1) is ``sqrt(2 + 16) = 4.243``
long; the piece from the grid corner (0.5, 0.5), on that move, to (1, 1) is half of it,
2.121. The piece (0.5, 0) -> (0.5, 1) crosses the patch where ``z = 4 u v`` with
``u = 1/2``: ``z = 2 v``, ``sqrt(1 + 4) = 2.236`` long.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from service.engine.segments import ON_SEGMENT, pieces

#: A piece runs along a move's line only if its direction is the move's within this
#: (the sine of the angle): a piece a hair long near a centre has no direction of its own
#: to borrow from the ``ON_SEGMENT`` test of its two ends.
ALONG_SINE = 1e-6


@numba.njit(cache=True, nogil=True)
def mean_sqrt(w0, w1):  # pragma: no cover - compiled
    """The mean of ``sqrt(1 + w**2)`` for ``w`` running linearly from ``w0`` to ``w1``.

    ``(F(w1) - F(w0)) / (w1 - w0)``; when ``w0`` and ``w1`` have one sign both
    differences are rewritten so that ``w1 - w0`` divides out exactly.
    """
    s0 = math.sqrt(1.0 + w0 * w0)
    if w0 == w1:
        return s0
    s1 = math.sqrt(1.0 + w1 * w1)
    d = w1 - w0
    if w0 * w1 > 0.0:
        sm = w0 + w1
        g = sm * (1.0 + w0 * w0 + w1 * w1) / (w1 * s1 + w0 * s0)
        k = sm / (w1 * s0 + w0 * s1)
        x = d * k
        h = k * (1.0 - x * x / 6.0) if abs(x) < 1e-8 else math.asinh(x) / d
        return (g + h) / 2.0
    return ((w1 * s1 - w0 * s0) + (math.asinh(w1) - math.asinh(w0))) / (2.0 * d)


@numba.njit(cache=True, nogil=True)
def arc(a, b, metres, t0, t1):  # pragma: no cover - compiled
    """3-D length of the part ``[t0, t1]`` of a piece ``metres`` long whose height is
    ``a t**2 + b t + c``."""
    if metres == 0.0 or t1 <= t0:
        return 0.0
    w0 = (2.0 * a * t0 + b) / metres
    w1 = (2.0 * a * t1 + b) / metres
    return metres * (t1 - t0) * mean_sqrt(w0, w1)


@numba.njit(cache=True, nogil=True)
def _integer_crossings(p, q, lo, hi):  # pragma: no cover - compiled
    """Parameters ``t`` in (0, 1) where ``p + t (q - p)`` is an integer in ``[lo, hi]``."""
    d = q - p
    if d == 0.0:
        return np.empty(0, dtype=np.float64)
    a, b = min(p, q), max(p, q)
    k0 = max(math.floor(a) + 1.0, lo)
    k1 = min(math.ceil(b) - 1.0, hi)
    n = int(k1 - k0) + 1 if k1 >= k0 else 0
    out = np.empty(n, dtype=np.float64)
    for i in range(n):
        out[i] = ((k0 + i) - p) / d
    if d < 0.0:
        out = out[::-1].copy()
    return out


@numba.njit(cache=True, nogil=True)
def _move_line(pr, pc, qr, qc, dr, dc):  # pragma: no cover - compiled
    """``(k, base row, base col, t_lo, t_hi)``: the move line the piece runs along on
    ``[t_lo, t_hi]`` (``k = -1``: none).

    A move ``m`` (with coprime components, as every king's and knight's move) has its
    lattice lines ``mc * r - mr * c = n``. A piece in the move's direction (within
    :data:`ALONG_SINE`) runs along the line nearest its start where it is within
    ``ON_SEGMENT`` cells of it: a property of each point and of the piece's direction, so
    the same for every part of a piece (a piece crossing the line at a small angle runs
    along it only while it is that near). ``base`` is a centre on the line."""
    length = math.hypot(qr - pr, qc - pc)
    for k in range(dr.size):
        mr, mc = dr[k], dc[k]
        if mr < 0 or (mr == 0 and mc < 0):
            continue  # each direction once
        norm = math.sqrt(float(mr * mr + mc * mc))
        if abs((qr - pr) * mc - (qc - pc) * mr) > ALONG_SINE * length * norm:
            continue
        e0 = mc * pr - mr * pc
        n = math.floor(e0 + 0.5)
        off = e0 - n  # (both without cancellation: the band's edges to the last bits)
        de = mc * (qr - pr) - mr * (qc - pc)
        tol = ON_SEGMENT * norm
        if de == 0.0:
            if abs(off) > tol:
                continue
            lo, hi = 0.0, 1.0
        else:
            t1, t2 = (-tol - off) / de, (tol - off) / de
            lo, hi = max(min(t1, t2), 0.0), min(max(t1, t2), 1.0)
            if lo >= hi:
                continue
        if mc == 1 or mc == -1:
            return k, n * mc, 0.0, lo, hi
        return k, 0.0, -n * mr, lo, hi
    return -1, 0.0, 0.0, 0.0, 0.0


@numba.njit(cache=True, nogil=True)
def _z(elev, r, c):  # pragma: no cover - compiled
    return np.float64(elev[r, c])


@numba.njit(cache=True, nogil=True)
def profile(pr, pc, qr, qc, elev, res_y, res_x, dr, dc):  # pragma: no cover - compiled
    """The ground under piece ``p -> q``: ``(t_end, a, b)`` per part (the first part begins
    at ``t = 0``), the height on a part being ``a t**2 + b t + const``."""
    rows, cols = elev.shape
    ar = _integer_crossings(pr, qr, 0.0, rows - 1.0)
    ac = _integer_crossings(pc, qc, 0.0, cols - 1.0)
    k, br, bc, lo, hi = _move_line(pr, pc, qr, qc, dr, dc)
    cuts = np.empty(ar.size + ac.size + 2, dtype=np.float64)
    cuts[: ar.size] = ar
    cuts[ar.size : ar.size + ac.size] = ac
    m = ar.size + ac.size
    if k >= 0:  # where the piece begins or ends to run along the move line
        for edge in (lo, hi):
            if 0.0 < edge < 1.0:
                cuts[m] = edge
                m += 1
    n = m + 1
    t_end = np.empty(n, dtype=np.float64)
    t_end[:m] = np.sort(cuts[:m])
    t_end[n - 1] = 1.0
    qa = np.zeros(n, dtype=np.float64)
    qb = np.zeros(n, dtype=np.float64)
    drr, dcc = qr - pr, qc - pc
    t0 = 0.0
    for m in range(n):
        t1 = t_end[m]
        tm = 0.5 * (t0 + t1)
        rm, cm = pr + tm * drr, pc + tm * dcc
        t0 = t1
        if k >= 0 and lo <= tm <= hi:
            mr, mc = float(dr[k]), float(dc[k])
            norm2 = mr * mr + mc * mc
            sig_p = ((pr - br) * mr + (pc - bc) * mc) / norm2
            sig_q = ((qr - br) * mr + (qc - bc) * mc) / norm2
            jj = math.floor(sig_p + tm * (sig_q - sig_p))
            ra, ca = int(br + jj * mr), int(bc + jj * mc)
            rb, cb = int(ra + mr), int(ca + mc)
            if 0 <= ra < rows and 0 <= ca < cols and 0 <= rb < rows and 0 <= cb < cols:
                rise = _z(elev, rb, cb) - _z(elev, ra, ca)
                qb[m] = 0.0 if rise != rise else rise * (sig_q - sig_p)
                continue
        qa[m], qb[m] = _patch(elev, pr, pc, drr, dcc, rm, cm)
    return t_end, qa, qb


@numba.njit(cache=True, nogil=True)
def _patch(elev, pr, pc, drr, dcc, rm, cm):  # pragma: no cover - compiled
    """``(a, b)`` of the bilinear height along ``p + t (dr, dc)`` on the patch holding the
    point ``(rm, cm)`` (clamped to the lattice of centres; level with a NaN corner)."""
    rows, cols = elev.shape
    r0, u0, p = _axis(pr, drr, rm, rows)
    c0, v0, q = _axis(pc, dcc, cm, cols)
    r1, c1 = min(r0 + 1, rows - 1), min(c0 + 1, cols - 1)
    z00, z10 = _z(elev, r0, c0), _z(elev, r1, c0)
    z01, z11 = _z(elev, r0, c1), _z(elev, r1, c1)
    s = z00 + z10 + z01 + z11
    if s != s:
        return 0.0, 0.0
    ca, cb, cc = z10 - z00, z01 - z00, z11 - z10 - z01 + z00
    return cc * p * q, ca * p + cb * q + cc * (u0 * q + v0 * p)


@numba.njit(cache=True, nogil=True)
def _axis(p0, d, mid, size):  # pragma: no cover - compiled
    """``(patch index, u at t = 0, du/dt)`` along one axis: inside the lattice ``u`` runs
    with the piece, outside it is clamped to the border (constant)."""
    base = min(max(int(math.floor(mid)), 0), max(size - 2, 0))
    if 0.0 <= mid <= size - 1.0:
        return base, p0 - base, d
    return base, min(max(mid, 0.0), size - 1.0) - base, 0.0


@numba.njit(cache=True, nogil=True)
def piece_length(pr, pc, qr, qc, elev, res_y, res_x, dr, dc):  # pragma: no cover - compiled
    """The 3-D length of piece ``p -> q`` over the ground."""
    metres = math.hypot((qr - pr) * res_y, (qc - pc) * res_x)
    t_end, qa, qb = profile(pr, pc, qr, qc, elev, res_y, res_x, dr, dc)
    total = 0.0
    t0 = 0.0
    for m in range(t_end.size):
        total += arc(qa[m], qb[m], metres, t0, t_end[m])
        t0 = t_end[m]
    return total


@numba.njit(cache=True, nogil=True)
def piece_cost(pr, pc, qr, qc, codes, lut, elev, res_y, res_x, dr, dc):  # pragma: no cover
    """Slowness times 3-D length over piece ``p -> q``, cut by the cells it crosses (the
    caller checks it is not blocked: :func:`~.segments.segment_cost`)."""
    rows, cols = codes.shape
    metres = math.hypot((qr - pr) * res_y, (qc - pc) * res_x)
    if metres == 0.0:
        return 0.0
    c_end, cr, ccol, _ = pieces(pr, pc, qr, qc, rows, cols)
    t_end, qa, qb = profile(pr, pc, qr, qc, elev, res_y, res_x, dr, dc)
    total = 0.0
    lo = 0.0
    j = 0
    for i in range(c_end.size):
        s = lut[codes[cr[i], ccol[i]]]
        if s == np.inf:
            return np.inf
        hi = c_end[i]
        while True:
            top = min(hi, t_end[j])
            total += s * arc(qa[j], qb[j], metres, lo, top)
            lo = top
            if t_end[j] <= hi and j < t_end.size - 1:
                j += 1
            if lo >= hi:
                break
    return total
