"""Exact multi-source Dijkstra over the whole grid with a bucket queue (Dial's algorithm).

What landmark tables are made of (:mod:`.landmarks`): every cell's distance to the
nearest root, on the corner-cutting graph (all eight steps between passable cells).
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.astar import DC, DR


@numba.njit(cache=True, nogil=True)
def dial(codes, lut, roots, res_y, res_x, width, max_step, dist):  # pragma: no cover
    """Exact multi-source Dijkstra with a bucket queue (Dial); fills ``dist``.

    Buckets are ``width`` wide and no step costs less than ``width``, so a cell taken
    from the current bucket can no longer improve: each cell is settled once, in O(1).
    Cells sit in doubly linked bucket lists (21 bytes a cell with ``dist``); returns
    the largest finite distance.
    """
    rows, cols = codes.shape
    n = rows * cols
    flat = codes.ravel()
    nb = int(max_step / width) + 2
    head = np.full(nb, -1, dtype=np.int32)
    nxt = np.empty(n, dtype=np.int32)
    prv = np.empty(n, dtype=np.int32)
    bk = np.empty(n, dtype=np.int32)  # the bucket each queued cell sits in
    state = np.zeros(n, dtype=np.int8)  # 0 unseen, 1 queued, 2 settled
    half = np.empty(8, dtype=np.float64)
    for k in range(8):
        half[k] = np.hypot(DR[k] * res_y, DC[k] * res_x) / 2.0
    dist[:] = np.inf
    queued = 0
    for v in roots:
        if state[v] == 0:
            dist[v] = 0.0
            state[v] = 1
            bk[v] = 0
            link(head, nxt, prv, 0, v)
            queued += 1
    top = 0.0
    bucket = 0
    current = 0  # absolute bucket number
    while queued > 0:
        u = head[bucket]
        if u < 0:
            bucket += 1
            current += 1
            if bucket == nb:
                bucket = 0
            continue
        head[bucket] = nxt[u]
        if nxt[u] >= 0:
            prv[nxt[u]] = -1
        queued -= 1
        state[u] = 2
        du = dist[u]
        top = du
        ur = u // cols
        uc = u - ur * cols
        su = lut[flat[u]]
        for k in range(8):
            vr = ur + DR[k]
            vc = uc + DC[k]
            if vr < 0 or vr >= rows or vc < 0 or vc >= cols:
                continue
            v = vr * cols + vc
            if state[v] == 2:
                continue
            sv = lut[flat[v]]
            if sv == np.inf:
                continue
            nd = du + half[k] * (su + sv)
            if nd < dist[v]:
                if state[v] == 1:
                    unlink(head, nxt, prv, bk[v], v)
                else:
                    state[v] = 1
                    queued += 1
                dist[v] = nd
                # Rounding can put nd a hair below the current bucket: keep it there.
                b = max(int(nd / width), current) % nb
                bk[v] = b
                link(head, nxt, prv, b, v)
    return top


@numba.njit(cache=True, nogil=True, inline="always")
def link(head, nxt, prv, b, v):  # pragma: no cover
    h = head[b]
    nxt[v] = h
    prv[v] = -1
    if h >= 0:
        prv[h] = v
    head[b] = v


@numba.njit(cache=True, nogil=True, inline="always")
def unlink(head, nxt, prv, b, v):  # pragma: no cover
    p = prv[v]
    q = nxt[v]
    if p >= 0:
        nxt[p] = q
    else:
        head[b] = q
    if q >= 0:
        prv[q] = p
