"""Viewsheds: which cells an observer can see, from an elevation grid.

Line of sight (the R3 definition, after Franklin & Ray): the sight line runs from
``eye_height_m`` above the observer's cell centre to ``target_height_m`` above the
target's cell centre. The terrain is sampled where the line crosses a row or column of
cell centres, linearly interpolated between the two centres on either side; the target
is visible if no sample lies above the line. Cells whose centre is farther than
``range_m`` from the observer's, and cells of unknown (NaN) elevation, are not visible;
NaN samples never block. Neither earth curvature nor refraction is applied (over
3 km the earth drops 0.7 m below the tangent plane).

The kernel walks every target's line exactly as stated; :func:`reference_visible` does
the same for one target by dense bilinear sampling, for the tests.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numba
import numpy as np


def window_of(
    observer: tuple[int, int], sampling: tuple[float, float], range_m: float, shape: tuple[int, int]
) -> tuple[int, int, int, int]:
    """``(row0, row1, col0, col1)``: the cells within ``range_m`` of ``observer``'s box."""
    reach_r = int(range_m // sampling[0])
    reach_c = int(range_m // sampling[1])
    r, c = observer
    return (
        max(0, r - reach_r),
        min(shape[0], r + reach_r + 1),
        max(0, c - reach_c),
        min(shape[1], c + reach_c + 1),
    )


def add_viewshed(
    visible: np.ndarray,
    elevation: np.ndarray,
    observer: tuple[int, int],
    sampling: tuple[float, float],
    eye_height_m: float,
    target_height_m: float,
    range_m: float,
) -> tuple[int, int, int, int]:
    """Mark in ``visible`` (bool, same shape) the cells ``observer`` sees; their window.

    Parameters
    ----------
    visible : 2-D bool array
        Cells already marked stay marked (a union over observers).
    elevation : 2-D float array
        Ground height per cell (m), NaN where unknown.
    observer : (row, col)
    sampling : (res_y, res_x)
        Cell size in metres.
    eye_height_m, target_height_m, range_m : float
        Heights above ground of the eye and of what is looked for; the greatest
        centre-to-centre distance seen.

    Raises
    ------
    ValueError
        If the shapes differ, the observer lies outside the grid or on unknown
        elevation, or a height or range is negative or not finite.
    """
    if visible.shape != elevation.shape or visible.dtype != np.bool_:
        raise ValueError("visible must be a bool array of the elevation's shape")
    r, c = int(observer[0]), int(observer[1])
    if not (0 <= r < elevation.shape[0] and 0 <= c < elevation.shape[1]):
        raise ValueError(f"observer cell {(r, c)} lies outside the grid")
    if not np.isfinite(elevation[r, c]):
        raise ValueError(f"observer cell {(r, c)} has no known elevation")
    for value in (eye_height_m, target_height_m, range_m):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError("heights and range must be finite and >= 0")
    window = window_of((r, c), sampling, range_m, elevation.shape)
    _sweep(
        elevation,
        r,
        c,
        float(eye_height_m),
        float(target_height_m),
        float(sampling[0]),
        float(sampling[1]),
        float(range_m),
        *window,
        visible,
    )
    return window


@numba.njit(cache=True, nogil=True)
def _sweep(
    elev, r0, c0, eye, target, res_y, res_x, range_m, row0, row1, col0, col1, out
):  # pragma: no cover
    z0 = elev[r0, c0] + eye
    for r in range(row0, row1):
        for c in range(col0, col1):
            if out[r, c] or not np.isfinite(elev[r, c]):
                continue
            dr, dc = r - r0, c - c0
            if math.hypot(dr * res_y, dc * res_x) > range_m:
                continue
            if _clear(elev, r0, c0, dr, dc, z0, elev[r, c] + target):
                out[r, c] = True


@numba.njit(cache=True, nogil=True, inline="always")
def _clear(elev, r0, c0, dr, dc, z0, zt):  # pragma: no cover
    """No crossing sample of the line ``(r0, c0, z0) -> (r0 + dr, c0 + dc, zt)`` above it."""
    adr, adc = abs(dr), abs(dc)
    for k in range(1, adc):  # columns of cell centres crossed
        t = k / adc
        cc = c0 + (k if dc > 0 else -k)
        if _above(elev[:, cc], r0 + t * dr, z0 + t * (zt - z0)):
            return False
    for k in range(1, adr):  # rows of cell centres crossed
        t = k / adr
        rr = r0 + (k if dr > 0 else -k)
        if _above(elev[rr, :], c0 + t * dc, z0 + t * (zt - z0)):
            return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _above(line, at, height):  # pragma: no cover
    lo = int(math.floor(at))
    f = at - lo
    z = line[lo] if f == 0.0 else line[lo] * (1.0 - f) + line[lo + 1] * f
    return z > height  # NaN never blocks


def reference_visible(
    elevation, observer, target, sampling, eye_height_m, target_height_m, range_m
):
    """``(visible, margin)`` for one target, in plain Python with exact fractions.

    Every point where the sight line crosses a row or column of cell centres is found
    as an exact fraction of the line, and the terrain there is the bilinear
    interpolation of the four surrounding centres (on a centre line, the two beside
    it). ``margin`` is the least clearance of the line over those samples (m); where
    ``|margin| < 1e-9`` the float kernel and this may disagree by rounding.
    """
    (r0, c0), (r1, c1) = observer, target
    if not math.isfinite(elevation[r1][c1]):
        return False, math.inf
    if math.hypot((r1 - r0) * sampling[0], (c1 - c0) * sampling[1]) > range_m:
        return False, math.inf
    z0 = float(elevation[r0][c0]) + eye_height_m
    zt = float(elevation[r1][c1]) + target_height_m
    dr, dc = r1 - r0, c1 - c0
    crossings = {Fraction(k, abs(dc)) for k in range(1, abs(dc))}
    crossings |= {Fraction(k, abs(dr)) for k in range(1, abs(dr))}
    margin = math.inf
    for t in sorted(crossings):
        z = _bilinear(elevation, r0 + t * dr, c0 + t * dc)
        if math.isfinite(z):
            margin = min(margin, z0 + float(t) * (zt - z0) - z)
    return margin >= 0, margin


def _bilinear(elevation, r: Fraction, c: Fraction) -> float:
    """Height at fractional cell indices ``(r, c)``, bilinear between cell centres."""
    lo_r, lo_c = math.floor(r), math.floor(c)
    fr, fc = float(r - lo_r), float(c - lo_c)
    total = 0.0
    for i, wr in ((0, 1.0 - fr), (1, fr)):
        for j, wc in ((0, 1.0 - fc), (1, fc)):
            if wr and wc:
                total += wr * wc * float(elevation[lo_r + i][lo_c + j])
    return total


def exposed_grid(codes: np.ndarray, lut: np.ndarray, visible: np.ndarray, exposure_weight: float):
    """``(codes, lut)`` of ``slowness * (1 + exposure_weight * visible)``.

    Visible cells get codes shifted past the table, whose second half holds the
    weighted slownesses; NO-GO stays ``inf``.

    Raises
    ------
    ValueError
        If ``exposure_weight`` is negative or not finite, or the shapes differ.
    """
    if not (math.isfinite(exposure_weight) and exposure_weight >= 0):
        raise ValueError("exposure_weight must be finite and >= 0")
    if visible.shape != codes.shape:
        raise ValueError("visible must have the grid's shape")
    levels = lut.size
    dtype = np.uint16 if 2 * levels <= 1 << 16 else np.uint32
    shifted = codes.astype(dtype) + visible.astype(dtype) * dtype(levels)
    return shifted, np.concatenate((lut, lut * (1.0 + exposure_weight)))
