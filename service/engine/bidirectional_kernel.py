"""The compiled core of :mod:`.bidirectional`: two A* searches with one shared potential.

Only :mod:`.bidirectional` calls these. The state words, heaps and scratch arrays are
those of :mod:`.astar_kernel` (one :class:`~service.engine.astar.Workspace` a side).
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.astar_kernel import (
    CLOSED,
    DC,
    DR,
    EXHAUSTED,
    FLAG_BITS,
    FOUND,
    ROOT,
    heuristic,
    target_row,
)
from service.engine.heap import grow, push, sift_down

BUDGET = 3


@numba.njit(cache=True, nogil=True, inline="always")
def potential(
    v,
    vr,
    vc,
    cols,
    aim_t,
    tr,
    tc,
    hoff_t,
    dk_t,
    tt_t,
    aim_s,
    sr,
    sc,
    hoff_s,
    dk_s,
    tt_s,
    hy,
    hx,
    hd,
    tables,
    row_of,
    k_count,
):  # pragma: no cover - compiled
    """``(pi_t(v) - pi_s(v)) / 2``: forward keys add it, backward keys subtract it."""
    ht = heuristic(v, vr, vc, tr, tc, hy, hx, hd, hoff_t, tables, row_of, tt_t, dk_t, k_count)
    hs = heuristic(v, vr, vc, sr, sc, hy, hx, hd, hoff_s, tables, row_of, tt_s, dk_s, k_count)
    return 0.5 * (ht - hs)


@numba.njit(cache=True, nogil=True)
def search(
    codes,
    lut,
    f_roots,
    f_g0,
    b_roots,
    b_g0,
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
    gf,
    sf,
    genf,
    hkf,
    hnf,
    visf,
    gb,
    sb,
    genb,
    hkb,
    hnb,
    visb,
    pc,
    pst,
    budget,
):  # pragma: no cover - compiled
    """Bidirectional A* from the start's entries (forward, ``f_*``) and the destination's
    (backward, ``b_*``) with the consistent average potential; stops when the two queue
    minima sum to at least the best meeting cost ``mu``.

    Returns ``(status, mu, a, b, expanded, arrays...)``: the best path is the forward tree
    from the start to cell ``a``, the step ``a -> b`` (or nothing when ``a == b``), and the
    backward tree from ``b`` to the destination.
    """
    rows, cols = codes.shape
    flat = codes.ravel()
    tr, tc, hy, hx, hd, tt_t, k_count = target_row(
        aim_t, cols, res_y, res_x, hscale, tables, row_of
    )
    sr, sc, _, _, _, tt_s, k_s = target_row(aim_s, cols, res_y, res_x, hscale, tables, row_of)
    if k_s < k_count:
        k_count = k_s  # one side's region without landmarks: octile only
    half = np.empty(8, dtype=np.float64)
    for k in range(8):
        half[k] = np.hypot(DR[k] * res_y, DC[k] * res_x) / 2.0
    off = DR * cols + DC
    stampf = np.uint32(genf << FLAG_BITS)
    stampb = np.uint32(genb << FLAG_BITS)
    hkf = grow(hkf, f_roots.size + 9)
    hnf = grow(hnf, f_roots.size + 9)
    hkb = grow(hkb, b_roots.size + 9)
    hnb = grow(hnb, b_roots.size + 9)
    visf = grow(visf, f_roots.size)
    visb = grow(visb, b_roots.size)
    sizef = 0
    sizeb = 0
    nvf = 0
    nvb = 0
    mu = np.inf
    ma = -1
    mb = -1
    for side in range(2):
        roots = f_roots if side == 0 else b_roots
        g0 = f_g0 if side == 0 else b_g0
        sign = 1.0 if side == 0 else -1.0
        for i in range(roots.size):
            v = roots[i]
            g = gf if side == 0 else gb
            st = sf if side == 0 else sb
            gen = genf if side == 0 else genb
            if st[v] >> FLAG_BITS == gen:
                if g0[i] >= g[v]:
                    continue
            elif side == 0:
                visf[nvf] = v
                nvf += 1
            else:
                visb[nvb] = v
                nvb += 1
            st[v] = (gen << FLAG_BITS) | ROOT
            g[v] = g0[i]
            if pst[v] != genf:
                pc[v] = potential(
                    v,
                    v // cols,
                    v % cols,
                    cols,
                    aim_t,
                    tr,
                    tc,
                    hoff_t,
                    dk_t,
                    tt_t,
                    aim_s,
                    sr,
                    sc,
                    hoff_s,
                    dk_s,
                    tt_s,
                    hy,
                    hx,
                    hd,
                    tables,
                    row_of,
                    k_count,
                )
                pst[v] = genf
            p = pc[v]
            if side == 0:
                push(hkf, hnf, sizef, g0[i] + sign * p, v)
                sizef += 1
            else:
                push(hkb, hnb, sizeb, g0[i] + sign * p, v)
                sizeb += 1
    expanded = 0
    while True:
        topf = hkf[0] if sizef > 0 else np.inf
        topb = hkb[0] if sizeb > 0 else np.inf
        if topf + topb >= mu or (sizef == 0 and sizeb == 0):
            break
        if sizef == 0 or sizeb == 0:
            break  # one side is exhausted: every meeting has been seen
        forward = topf <= topb
        if forward:
            u = hnf[0]
            sizef -= 1
            if sizef > 0:
                sift_down(hkf, hnf, sizef, hkf[sizef], hnf[sizef])
            g, st, gen, stamp, og, ost, ogen = gf, sf, genf, stampf, gb, sb, genb
        else:
            u = hnb[0]
            sizeb -= 1
            if sizeb > 0:
                sift_down(hkb, hnb, sizeb, hkb[sizeb], hnb[sizeb])
            g, st, gen, stamp, og, ost, ogen = gb, sb, genb, stampb, gf, sf, genf
        su_state = st[u]
        if su_state & CLOSED:
            continue
        st[u] = su_state | CLOSED
        expanded += 1
        if budget > 0 and expanded > budget:
            return BUDGET, mu, ma, mb, expanded, hkf, hnf, visf, nvf, hkb, hnb, visb, nvb
        gu = g[u]
        if ost[u] >> FLAG_BITS == ogen and gu + og[u] < mu:
            mu = gu + og[u]
            ma = u
            mb = u
        ur = u // cols
        uc = u - ur * cols
        inner = 0 < ur < rows - 1 and 0 < uc < cols - 1
        if forward:
            if sizef + 9 > hkf.size:
                hkf = grow(hkf, sizef + 9)
                hnf = grow(hnf, sizef + 9)
        elif sizeb + 9 > hkb.size:
            hkb = grow(hkb, sizeb + 9)
            hnb = grow(hnb, sizeb + 9)
        su = lut[flat[u]]
        for k in range(8):
            vr = ur + DR[k]
            vc = uc + DC[k]
            if not inner and (vr < 0 or vr >= rows or vc < 0 or vc >= cols):
                continue
            v = u + off[k]
            sv_state = st[v]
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
            if fresh:
                if forward:
                    if nvf == visf.size:
                        visf = grow(visf, nvf + 1)
                    visf[nvf] = v
                    nvf += 1
                else:
                    if nvb == visb.size:
                        visb = grow(visb, nvb + 1)
                    visb[nvb] = v
                    nvb += 1
            elif nd >= g[v]:
                continue
            g[v] = nd
            st[v] = stamp | k
            if ost[v] >> FLAG_BITS == ogen and nd + og[v] < mu:
                mu = nd + og[v]
                ma = u if forward else v
                mb = v if forward else u
            if pst[v] != genf:
                pc[v] = potential(
                    v,
                    vr,
                    vc,
                    cols,
                    aim_t,
                    tr,
                    tc,
                    hoff_t,
                    dk_t,
                    tt_t,
                    aim_s,
                    sr,
                    sc,
                    hoff_s,
                    dk_s,
                    tt_s,
                    hy,
                    hx,
                    hd,
                    tables,
                    row_of,
                    k_count,
                )
                pst[v] = genf
            p = pc[v]
            if forward:
                push(hkf, hnf, sizef, nd + p, v)
                sizef += 1
            else:
                push(hkb, hnb, sizeb, nd - p, v)
                sizeb += 1
    status = FOUND if mu < np.inf else EXHAUSTED
    return status, mu, ma, mb, expanded, hkf, hnf, visf, nvf, hkb, hnb, visb, nvb
