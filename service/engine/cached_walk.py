"""A time step toward a destination whose search tree the router's cache holds, in one
compiled call.

Read off a tree, a simulator's time step is: where the start point joins the graph
(:func:`.segments.entries`, and the direct segment when the destination is that near),
the cheapest settled entry and its chain to the root (:func:`.reuse_kernel.lookup`), the
polyline through it (:func:`.reuse_kernel.polyline`) and the walk along that polyline
(:func:`.walk.walk_kernel`). Called one by one from Python each is a few microseconds of
dispatch and glue; :func:`walk_cached` runs the same kernels in that order in one call.
It answers only what they would: ``tests/engine/test_cached_walk.py`` holds it equal, to
the bit, to :meth:`.router.Router.path` with ``search=False`` followed by
:func:`.walk.polyline_walk`, and any case it does not take (no tree, a miss, a start in
NO-GO, a tree whose bound only the NumPy reference reads) returns ``None`` for that
path to answer.
"""

from __future__ import annotations

import numba
import numpy as np

from service.engine.points import as_point
from service.engine.resistance import TimeStep
from service.engine.reuse_kernel import MISS, lookup, polyline
from service.engine.router import Route, Router
from service.engine.segments import cell_of, entries, segment_cost
from service.engine.walk import STOP_SHORT_M, step_of, walk_kernel


def walk_cached(
    router: Router, start, dest, corner_cutting: bool, max_speed_mps: float, time_step_s: float
) -> tuple[Route, TimeStep] | None:
    """``(route, step)`` of one time step from ``start`` toward ``dest`` (centre
    coordinates) read off the router's cached tree, or ``None`` when there is none to read.
    """
    if router.cache.max_bytes <= 0 or not max_speed_mps > 0 or not time_step_s >= 0:
        return None
    p, q = as_point(start), as_point(dest)
    cc = bool(corner_cutting)
    tree = router.cache.get((q, cc))
    if tree is None:
        return None
    arrays = tree.lookup_arrays()
    if arrays is None:
        return None
    grid = router.grid
    res_y, res_x = router.sampling
    vmax = float(max_speed_mps)
    found = _step(
        grid.codes,
        grid.lut,
        p[0],
        p[1],
        q[0],
        q[1],
        res_y,
        res_x,
        cc,
        vmax,
        float(time_step_s),
        STOP_SHORT_M,
        *arrays,
    )
    kind, cost, k, pts, cells, start_slowness, walked = found
    if kind == MISS:
        return None
    tree.note_hint(k)
    router.cache.count(hit=True)
    route = Route(cells, float(cost), 0, "reuse", points=pts)
    return route, step_of(walked, pts, float(start_slowness), vmax)


@numba.njit(cache=True, nogil=True)
def _step(
    codes, lut, pr, pc, qr, qc, res_y, res_x, cc, vmax, limit, stop_short, *tree
):  # pragma: no cover - compiled
    """``(kind, cost, k, points, cells, start slowness, walk)``: the lookup's answer
    (:func:`.reuse_kernel.lookup`), its polyline and the walk along it; ``kind`` MISS
    (nothing else meaningful) when the tree does not answer or the start is NO-GO. ``tree``
    is what :meth:`.reuse.SearchTree.lookup_arrays` gives."""
    rows, cols = codes.shape
    ar, ac = cell_of(pr, pc, rows, cols)
    br, bc = cell_of(qr, qc, rows, cols)
    start_slowness = lut[codes[ar, ac]]
    empty_pts = np.zeros((0, 2), dtype=np.float64)
    empty_cells = np.zeros((0, 2), dtype=np.int64)
    miss_walk = (0, 0.0, 0.0, 0, 0.0, 0.0, 0, 0, 0, False)
    if not np.isfinite(start_slowness):
        return MISS, np.inf, -1, empty_pts, empty_cells, start_slowness, miss_walk
    centre = -1
    at_centre = pr == float(ar) and pc == float(ac)
    if at_centre:  # a point at its cell's centre joins that centre only (points._entries)
        ent = np.full(1, ar * cols + ac, dtype=np.int64)
        ent_cost = np.zeros(1)
    else:
        ent, ent_cost = entries(pr, pc, codes, lut, res_y, res_x, cc)
    direct = np.inf
    if -1 <= br - ar <= 1 and -1 <= bc - ac <= 1:  # segments.joins_directly, king's moves
        direct = segment_cost(pr, pc, qr, qc, codes, lut, res_y, res_x, cc)
    if direct == np.inf and at_centre:
        centre = ar * cols + ac
    kind, cost, chain, k = lookup(centre, ent, ent_cost, direct, cols, *tree)
    if kind == MISS:
        return MISS, np.inf, -1, empty_pts, empty_cells, start_slowness, miss_walk
    pts, cells = polyline(pr, pc, qr, qc, ar, ac, br, bc, chain, cols)
    walked = walk_kernel(pts, codes, lut, res_y, res_x, vmax, limit, cc, stop_short)
    return kind, cost, k, pts, cells, start_slowness, walked
