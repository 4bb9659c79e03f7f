"""Landmark potentials for searches other than the 8-neighbour kernel's.

The landmark tables (:mod:`.landmarks`) are made on the planar 8-neighbour graph with
corner cutting. They also bound a search toward a target *point* once shifted
(:func:`landmark_shift`), a search with knight's moves once scaled
(:func:`knight_scale`), and a slope-true search as they are; :func:`move_bounds` makes
the arguments of :func:`~.knight.astar_moves` from them.
"""

from __future__ import annotations

import math

import numpy as np

from service.engine.astar_kernel import NO_BOUNDS


def landmark_shift(
    bounds: tuple, aim: int, ent_ids: np.ndarray, ent_cost: np.ndarray, scale: float = 1.0
) -> np.ndarray:
    """Per landmark, ``delta = max_e (scale * |F(aim) - F(e)| - cost(e -> P))`` over the
    entries ``e`` of a target point ``P`` in cell ``aim`` (:func:`~.astar.point_target` says why
    the bound ``scale * |F(aim) - F(v)| - delta`` is consistent); ``inf`` turns a
    landmark off (a cell without a table row). ``scale`` is that of the potentials
    ``scale * F`` a kernel uses (:func:`knight_scale`)."""
    tables, row_of = bounds
    count = tables.shape[1] if tables.shape[0] > 0 else 0
    dk = np.zeros(max(count, 1))
    if count:
        rows = ent_ids if row_of.size == 0 else row_of[ent_ids]
        arow = aim if row_of.size == 0 else row_of[aim]
        if arow < 0 or (rows < 0).any():
            dk[:] = np.inf
        else:
            fa = tables[arow].astype(np.float64)
            fe = tables[rows].astype(np.float64)
            with np.errstate(invalid="ignore"):
                gap = scale * np.abs(fa[None, :] - fe) - ent_cost[:, None]
            gap[~np.isfinite(gap)] = np.inf
            dk = gap.max(axis=0)
    return dk


def knight_scale(sampling: tuple[float, float]) -> float:
    """The factor ``c`` that makes ``c * F`` a consistent potential for knight's moves,
    ``F`` a landmark table of the 8-neighbour graph with corner cutting (1-Lipschitz on
    its steps, :mod:`.landmarks`).

    A knight's move ``a -> b`` over ``c1, c2`` (two columns across, one row) costs
    ``K * S / 4`` with ``K`` its length and ``S`` the four cells' summed slowness. The
    two king's paths ``a, c1, b`` and ``a, c2, b`` (one straight step of ``res_x``, one
    diagonal ``D``) exist wherever the knight's move does, and together cost
    ``(res_x + D) * S / 2``; so ``|F(a) - F(b)|`` is at most their mean,
    ``(res_x + D) * S / 4``, which is the move's cost times ``(res_x + D) / K``.
    Likewise with rows and columns swapped. ``c`` is the smaller ratio ``K / (res + D)``
    (0.926 on square cells; 1 would overstate), shrunk by 1e-12 for rounding. King's
    moves cost what they cost in ``F``'s graph or more (without corner cutting, or
    slope-true), so ``c <= 1`` keeps them consistent too.

    >>> round(knight_scale((1.0, 1.0)), 6)
    0.92621
    """
    res_y, res_x = float(sampling[0]), float(sampling[1])
    diag = math.hypot(res_y, res_x)
    across = math.hypot(res_y, 2.0 * res_x) / (res_x + diag)
    down = math.hypot(2.0 * res_y, res_x) / (res_y + diag)
    return min(1.0, across, down) * (1.0 - 1e-12)


#: Landmarks a search of :func:`astar_moves` consults: those with the largest bounds at
#: its start. A knight's move relaxes 16 neighbours, so each landmark read costs twice
#: what it costs the 8-neighbour kernel; any subset of consistent bounds is consistent.
ACTIVE_LANDMARKS = 6


def move_bounds(
    bounds: tuple,
    aim: int,
    tgt_ids,
    tgt_cost,
    sampling: tuple[float, float],
    moves: int,
    src_ids=None,
    active: int = ACTIVE_LANDMARKS,
) -> tuple:
    """The landmark arguments of :func:`astar_moves` (``tables, row_of, active, tt, dk,
    lscale``) toward a target in cell ``aim`` reached from ``tgt_ids`` at ``tgt_cost``,
    from the 8-neighbour tables ``bounds = (tables, row_of)`` of the searched grid or of
    one whose costs are nowhere higher.

    ``lscale`` is :func:`knight_scale` with knight's moves, else 1 (a slope-true move is
    never cheaper than its planar one); ``dk`` shifts each bound for a target point as
    :func:`~.astar.point_target` does; ``active`` lists the ``active`` landmarks whose
    bound is largest at the first of ``src_ids`` (the first ``active`` without one), and
    ``tt``/``dk`` are theirs. No tables, or none for the target's region: no landmark."""
    tables, row_of = bounds
    none = (NO_BOUNDS[0], NO_BOUNDS[1], np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), 1.0)
    if tables.shape[0] == 0 or active <= 0:
        return none
    arow = aim if row_of.size == 0 else int(row_of[aim])
    if arow < 0:
        return none
    lscale = knight_scale(sampling) if moves == 16 else 1.0
    ids = np.ascontiguousarray(tgt_ids, dtype=np.int64)
    dk = landmark_shift(bounds, aim, ids, np.asarray(tgt_cost, dtype=np.float64), lscale)
    tt = tables[arow].astype(np.float64)
    keep = np.isfinite(tt) & np.isfinite(dk)
    score = np.zeros(tt.size)
    if src_ids is not None and len(src_ids):
        first = int(src_ids[0])
        srow = first if row_of.size == 0 else int(row_of[first])
        if srow >= 0:
            with np.errstate(invalid="ignore"):
                score = lscale * np.abs(tt - tables[srow].astype(np.float64)) - dk
    score = np.where(keep & np.isfinite(score), score, -np.inf)
    order = np.argsort(-score, kind="stable")[:active]
    order = np.sort(order[np.isfinite(score[order])]).astype(np.int64)
    if order.size == 0:
        return none
    return tables, row_of, order, tt[order], dk[order], lscale
