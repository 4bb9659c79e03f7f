"""The compiled core of :mod:`.bidirectional`: two A* searches with one shared potential.

Only :mod:`.bidirectional` calls these. A cell's whole state is one 32-byte record, so
a search touches one cache line a cell, not six: ``rec[v, 0]`` and ``rec[v, 1]`` its
cost from the start and to the destination, ``rec[v, 2]`` its potential, and in the
last eight bytes (``word[v, 6]``, ``word[v, 7]``, the same buffer as ``uint32``) the
state words of the two sides, as in :mod:`.astar_kernel` (generation << FLAG_BITS |
flag). One generation serves both sides; a potential counts once either side has
labelled the cell in the current generation.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.astar_kernel import (
    CLOSED,
    DC,
    DIRECTION,
    DR,
    EXHAUSTED,
    FLAG_BITS,
    FOUND,
    ROOT,
    octile,
    target_row,
)
from service.engine.heap import grow, push, sift_down

BUDGET = 3
STATE = 6  # word[v, STATE + side]: the state word of side 0 (forward) or 1 (backward)


@numba.njit(cache=True, nogil=True, inline="always")
def potential(v, vr, vc, aim, hy, hx, hd, tables, row_of, k_count):  # pragma: no cover
    """``(pi_t(v) - pi_s(v)) / 2``: forward keys add it, backward keys subtract it.

    ``pi_t`` and ``pi_s`` are :func:`~.astar_kernel.heuristic` toward the destination and
    the start, fused so a landmark row is read once. ``aim`` is ``(tr, tc, hoff_t, tt_t,
    dk_t, sr, sc, hoff_s, tt_s, dk_s)``; ``tt_*[k]`` is NaN for a landmark that cannot
    bound (NaN never wins a maximum), as an infinite table value ``f`` is skipped.
    """
    tr, tc, hoff_t, tt_t, dk_t, sr, sc, hoff_s, tt_s, dk_s = aim
    ht = octile(abs(vr - tr), abs(vc - tc), hy, hx, hd) - hoff_t
    hs = octile(abs(vr - sr), abs(vc - sc), hy, hx, hd) - hoff_s
    if k_count > 0:
        row = v if row_of.size == 0 else row_of[v]
        if row >= 0:
            for k in range(k_count):
                f = np.float64(tables[row, k])
                if f != np.inf:
                    a = abs(tt_t[k] - f) - dk_t[k]
                    if a > ht:
                        ht = a
                    b = abs(tt_s[k] - f) - dk_s[k]
                    if b > hs:
                        hs = b
    return 0.5 * ((ht if ht > 0.0 else 0.0) - (hs if hs > 0.0 else 0.0))


@numba.njit(cache=True, nogil=True)
def _usable(tt, dk, k_count):  # pragma: no cover - compiled
    """``tt`` with NaN where the landmark or its shift is infinite (it bounds nothing)."""
    out = np.full(max(k_count, 1), np.nan)
    for k in range(k_count):
        if tt[k] != np.inf and dk[k] != np.inf:
            out[k] = tt[k]
    return out


@numba.njit(cache=True, nogil=True)
def search(
    codes,
    lut,
    roots,
    g0,
    side_of,
    aim_t,
    hoff_t,
    dk_t,
    aim_s,
    hoff_s,
    dk_s,
    res_y,
    res_x,
    corner_cutting,
    hscale,
    tables,
    row_of,
    rec,
    word,
    gen,
    hkf,
    hnf,
    hkb,
    hnb,
    visf,
    visb,
    budget,
):  # pragma: no cover - compiled
    """Bidirectional A* from the roots (``side_of[i]`` 0: a start entry, searched
    forward; 1: a destination entry, backward) at costs ``g0``, with the consistent
    average potential; stops when the two queue minima sum to at least the best meeting
    cost ``mu``.

    Returns ``(status, mu, a, b, expanded, arrays...)``: the best path is the forward tree
    from the start to cell ``a``, the step ``a -> b`` (none when ``a == b``), and the
    backward tree from ``b`` to the destination.
    """
    rows, cols = codes.shape
    flat = codes.ravel()
    tr, tc, hy, hx, hd, tt_t, k_count = target_row(
        aim_t, cols, res_y, res_x, hscale, tables, row_of
    )
    sr, sc, _, _, _, tt_s, k_s = target_row(aim_s, cols, res_y, res_x, hscale, tables, row_of)
    k_count = min(k_count, k_s)  # one end's region without landmarks: octile only
    tt_t = _usable(tt_t, dk_t, k_count)
    tt_s = _usable(tt_s, dk_s, k_count)
    aim = (tr, tc, hoff_t, tt_t, dk_t, sr, sc, hoff_s, tt_s, dk_s)
    half = np.empty(8, dtype=np.float64)
    for k in range(8):
        half[k] = np.hypot(DR[k] * res_y, DC[k] * res_x) / 2.0
    off = DR * cols + DC
    stamp = np.uint32(gen << FLAG_BITS)
    hkf = grow(hkf, roots.size + 9)
    hnf = grow(hnf, roots.size + 9)
    hkb = grow(hkb, roots.size + 9)
    hnb = grow(hnb, roots.size + 9)
    visf = grow(visf, roots.size)
    visb = grow(visb, roots.size)
    sizef = 0
    sizeb = 0
    nvf = 0
    nvb = 0
    for i in range(roots.size):
        v = roots[i]
        sd = side_of[i]
        seen = word[v, STATE] >> FLAG_BITS == gen or word[v, STATE + 1] >> FLAG_BITS == gen
        if word[v, STATE + sd] >> FLAG_BITS == gen:
            if g0[i] >= rec[v, sd]:
                continue
        elif sd == 0:
            visf[nvf] = v
            nvf += 1
        else:
            visb[nvb] = v
            nvb += 1
        if not seen:
            rec[v, 2] = potential(v, v // cols, v % cols, aim, hy, hx, hd, tables, row_of, k_count)
        word[v, STATE + sd] = stamp | ROOT
        rec[v, sd] = g0[i]
        if sd == 0:
            push(hkf, hnf, sizef, g0[i] + rec[v, 2], v)
            sizef += 1
        else:
            push(hkb, hnb, sizeb, g0[i] - rec[v, 2], v)
            sizeb += 1
    mu = np.inf
    ma = -1
    mb = -1
    expanded = 0
    while sizef > 0 and sizeb > 0:  # one side exhausted: every meeting has been seen
        if hkf[0] + hkb[0] >= mu:
            break
        sd = 0 if sizef <= sizeb else 1
        if sd == 0:
            u = hnf[0]
            sizef -= 1
            if sizef > 0:
                sift_down(hkf, hnf, sizef, hkf[sizef], hnf[sizef])
        else:
            u = hnb[0]
            sizeb -= 1
            if sizeb > 0:
                sift_down(hkb, hnb, sizeb, hkb[sizeb], hnb[sizeb])
        od = 1 - sd
        su_state = word[u, STATE + sd]
        if su_state & CLOSED:
            continue
        word[u, STATE + sd] = su_state | CLOSED
        expanded += 1
        if budget > 0 and expanded > budget:
            return BUDGET, mu, ma, mb, expanded, hkf, hnf, visf, nvf, hkb, hnb, visb, nvb
        gu = rec[u, sd]
        if word[u, STATE + od] >> FLAG_BITS == gen and gu + rec[u, od] < mu:
            mu = gu + rec[u, od]
            ma = u
            mb = u
        ur = u // cols
        uc = u - ur * cols
        inner = 0 < ur < rows - 1 and 0 < uc < cols - 1
        if sizef + 9 > hkf.size:
            hkf = grow(hkf, sizef + 9)
            hnf = grow(hnf, sizef + 9)
        if sizeb + 9 > hkb.size:
            hkb = grow(hkb, sizeb + 9)
            hnb = grow(hnb, sizeb + 9)
        su = lut[flat[u]]
        for k in range(8):
            vr = ur + DR[k]
            vc = uc + DC[k]
            if not inner and (vr < 0 or vr >= rows or vc < 0 or vc >= cols):
                continue
            v = u + off[k]
            sv_state = word[v, STATE + sd]
            fresh = sv_state >> FLAG_BITS != gen
            if not fresh and sv_state & CLOSED:
                continue
            sv = lut[flat[v]]
            if sv == np.inf:
                continue
            if k >= 4 and not corner_cutting:
                if lut[flat[u + DC[k]]] == np.inf and lut[flat[u + off[k] - DC[k]]] == np.inf:
                    continue
            nd = gu + half[k] * (su + sv)
            other = word[v, STATE + od] >> FLAG_BITS == gen
            if fresh:
                if not other:
                    rec[v, 2] = potential(v, vr, vc, aim, hy, hx, hd, tables, row_of, k_count)
                if sd == 0:
                    if nvf == visf.size:
                        visf = grow(visf, nvf + 1)
                    visf[nvf] = v
                    nvf += 1
                else:
                    if nvb == visb.size:
                        visb = grow(visb, nvb + 1)
                    visb[nvb] = v
                    nvb += 1
            elif nd >= rec[v, sd]:
                continue
            rec[v, sd] = nd
            word[v, STATE + sd] = stamp | k
            if other and nd + rec[v, od] < mu:
                mu = nd + rec[v, od]
                ma = u if sd == 0 else v
                mb = v if sd == 0 else u
            if sd == 0:
                push(hkf, hnf, sizef, nd + rec[v, 2], v)
                sizef += 1
            else:
                push(hkb, hnb, sizeb, nd - rec[v, 2], v)
                sizeb += 1
    status = FOUND if mu < np.inf else EXHAUSTED
    return status, mu, ma, mb, expanded, hkf, hnf, visf, nvf, hkb, hnb, visb, nvb


@numba.njit(cache=True, nogil=True)
def trace(word, side, start, cols):  # pragma: no cover - compiled
    """The flat ids from ``start`` along side ``side``'s tree to its root."""
    n = 0
    node = start
    while word[node, STATE + side] & DIRECTION != ROOT:
        k = word[node, STATE + side] & DIRECTION
        node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
        n += 1
    out = np.empty(n + 1, dtype=np.int64)
    node = start
    for i in range(n + 1):
        out[i] = node
        if i < n:
            k = word[node, STATE + side] & DIRECTION
            node = (node // cols - DR[k]) * cols + (node % cols - DC[k])
    return out
