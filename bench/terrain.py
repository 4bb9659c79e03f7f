"""Seeded synthetic cost terrain, computable window by window (so 40 000² fits on disk).

Every cell's value depends only on its global ``(row, col)``, the seed and the raster
size, so any window can be made on its own and adjacent windows join seamlessly:

* slope: the gradient of a fractal (value-noise fBm) elevation, as cost 0..55;
* forest: a mid-frequency noise field over a threshold adds 25;
* lakes (low-frequency noise under a threshold) and buildings (rectangles in town
  blocks) are NO-GO (90): 5-10 % of the cells together;
* roads: jittered polylines across the raster, cost 0, drawn over everything (bridges).
"""

from __future__ import annotations

import numba
import numpy as np

NO_GO = 90


@numba.njit(cache=True, inline="always")
def _hash(ix, iy, salt):  # pragma: no cover - compiled
    h = (ix * 374761393 + iy * 668265263 + salt * 2147483647) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    h = h ^ (h >> 16)
    return (h & 0xFFFFFF) / 16777216.0


@numba.njit(cache=True)
def _fbm(row0, col0, h, w, salt, period, octaves, gain):  # pragma: no cover
    """Value-noise fBm in ``[0, 1)``-ish for the window, lattice values hashed per octave."""
    out = np.zeros((h, w), dtype=np.float32)
    amp = 1.0
    total = 0.0
    for o in range(octaves):
        p = period / (2.0**o)
        s = salt * 131 + o
        for i in range(h):
            y = (row0 + i) / p
            iy = int(np.floor(y))
            fy = y - iy
            sy = fy * fy * (3.0 - 2.0 * fy)
            last = -(2**62)
            a0 = a1 = b0 = b1 = 0.0
            for j in range(w):
                x = (col0 + j) / p
                ix = int(np.floor(x))
                if ix != last:
                    a0 = _hash(ix, iy, s)
                    a1 = _hash(ix + 1, iy, s)
                    b0 = _hash(ix, iy + 1, s)
                    b1 = _hash(ix + 1, iy + 1, s)
                    last = ix
                fx = x - ix
                sx = fx * fx * (3.0 - 2.0 * fx)
                top = a0 + (a1 - a0) * sx
                bot = b0 + (b1 - b0) * sx
                out[i, j] += amp * (top + (bot - top) * sy)
        total += amp
        amp *= gain
    for i in range(h):
        for j in range(w):
            out[i, j] /= total
    return out


@numba.njit(cache=True)
def _buildings(row0, col0, h, w, town, salt, block):  # pragma: no cover
    """Boolean mask of building rectangles: one per town block, hashed size and place."""
    out = np.zeros((h, w), dtype=np.bool_)
    for i in range(h):
        r = row0 + i
        br = r // block
        for j in range(w):
            if town[i, j] < 0.58:
                continue
            c = col0 + j
            bc = c // block
            u = _hash(bc, br, salt)
            if u < 0.35:
                continue
            bh = 3 + int(_hash(bc, br, salt + 1) * (block - 5))
            bw = 3 + int(_hash(bc, br, salt + 2) * (block - 5))
            ro = 1 + int(_hash(bc, br, salt + 3) * (block - bh - 1))
            co = 1 + int(_hash(bc, br, salt + 4) * (block - bw - 1))
            rr = r - br * block
            cc = c - bc * block
            out[i, j] = ro <= rr < ro + bh and co <= cc < co + bw
    return out


@numba.njit(cache=True)
def _draw_segments(mask, row0, col0, segs):  # pragma: no cover
    """Mark the 8-connected cells of each segment ``(r0, c0, r1, c1)`` inside the window."""
    h, w = mask.shape
    for k in range(segs.shape[0]):
        ra, ca, rb, cb = segs[k, 0], segs[k, 1], segs[k, 2], segs[k, 3]
        n = int(max(abs(rb - ra), abs(cb - ca))) + 1
        for t in range(n + 1):
            f = t / n
            r = int(np.floor(ra + (rb - ra) * f + 0.5)) - row0
            c = int(np.floor(ca + (cb - ca) * f + 0.5)) - col0
            if 0 <= r < h and 0 <= c < w:
                mask[r, c] = True
                if c + 1 < w:  # two cells wide: 4-connected, no diagonal-only links
                    mask[r, c + 1] = True


def road_segments(size: int, seed: int, spacing: int = 700) -> np.ndarray:
    """Jittered road polylines across a ``size`` x ``size`` raster, as segment rows."""
    rng = np.random.default_rng(seed)
    segs = []
    step = 160
    for axis in (0, 1):
        for base in np.arange(spacing / 2, size, spacing):
            along = np.arange(0, size + step, step, dtype=np.float64)
            across = base + np.cumsum(rng.normal(0, step * 0.35, along.size))
            across = np.clip(across, 0, size - 1)
            pts = (
                np.column_stack((across, along)) if axis == 1 else np.column_stack((along, across))
            )
            segs.append(np.column_stack((pts[:-1], pts[1:])))
    # A few long diagonals make the network less Manhattan-like.
    for _ in range(max(1, size // 2000)):
        a, b = rng.uniform(0, size - 1, 2), rng.uniform(0, size - 1, 2)
        segs.append(np.array([[a[0], 0.0, b[0], size - 1.0]]))
        segs.append(np.array([[0.0, a[1], size - 1.0, b[1]]]))
    return np.vstack(segs)


def elevation_window(row0: int, col0: int, h: int, w: int, seed: int = 7) -> np.ndarray:
    """Ground heights (m, float32, 0..400) of a window: the field the slope costs are from."""
    return _fbm(row0, col0, h, w, seed, 512.0, 7, 0.5) * np.float32(400.0)


def terrain_window(
    row0: int, col0: int, h: int, w: int, size: int, seed: int = 7, segs: np.ndarray | None = None
) -> np.ndarray:
    """Cost values (uint8, 0..90) of the window ``[row0, row0 + h) x [col0, col0 + w)``."""
    elev = elevation_window(row0 - 1, col0 - 1, h + 2, w + 2, seed)
    gy = (elev[2:, 1:-1] - elev[:-2, 1:-1]) / 2.0
    gx = (elev[1:-1, 2:] - elev[1:-1, :-2]) / 2.0
    slope = np.hypot(gx, gy)
    cost = np.clip(slope * 60.0, 0, 55)
    forest = _fbm(row0, col0, h, w, seed + 1, 96.0, 4, 0.5) > 0.56
    cost = cost + 25.0 * forest
    values = np.clip(np.rint(cost), 0, NO_GO - 1).astype(np.uint8)
    lakes = _fbm(row0, col0, h, w, seed + 2, 700.0, 4, 0.5) < 0.33
    town = _fbm(row0, col0, h, w, seed + 3, 900.0, 2, 0.5)
    values[lakes | _buildings(row0, col0, h, w, town, seed + 4, 14)] = NO_GO
    if segs is None:
        segs = road_segments(size, seed)
    r_lo = np.minimum(segs[:, 0], segs[:, 2])
    r_hi = np.maximum(segs[:, 0], segs[:, 2])
    c_lo = np.minimum(segs[:, 1], segs[:, 3])
    c_hi = np.maximum(segs[:, 1], segs[:, 3])
    near = (r_hi >= row0 - 1) & (r_lo <= row0 + h) & (c_hi >= col0 - 1) & (c_lo <= col0 + w)
    roads = np.zeros((h, w), dtype=np.bool_)
    _draw_segments(roads, row0, col0, np.ascontiguousarray(segs[near]))
    values[roads] = 0
    return values


def terrain(size: int = 4096, seed: int = 7, tile: int = 1024) -> np.ndarray:
    """The whole ``size`` x ``size`` terrain, made window by window."""
    segs = road_segments(size, seed)
    out = np.empty((size, size), dtype=np.uint8)
    for r in range(0, size, tile):
        for c in range(0, size, tile):
            h, w = min(tile, size - r), min(tile, size - c)
            out[r : r + h, c : c + w] = terrain_window(r, c, h, w, size, seed, segs)
    return out


def terrain_elevation(size: int = 4096, seed: int = 7, tile: int = 1024) -> np.ndarray:
    """The heights under :func:`terrain` (the same seed), made window by window."""
    out = np.empty((size, size), dtype=np.float32)
    for r in range(0, size, tile):
        for c in range(0, size, tile):
            h, w = min(tile, size - r), min(tile, size - c)
            out[r : r + h, c : c + w] = elevation_window(r, c, h, w, seed)
    return out
