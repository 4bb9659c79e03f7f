"""A raster far larger than the routes on it: generated tile by tile, read window by window.

``generate`` writes the seeded terrain of :mod:`bench.terrain` as a tiled GeoTIFF
(uint8, DEFLATE, 512 x 512 tiles, internal overviews) one strip of tiles at a time,
so memory stays at one strip whatever the size. ``route_queries`` then answers
routes of growing length on it through :class:`service.lazy.LazyCostRaster`, reporting
time, windows and cells read, and peak memory; past the window limit the answer is
``request_too_large``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.enums import Resampling
from rasterio.windows import Window

from bench.measure import peak_memory
from bench.terrain import road_segments, terrain_window
from service.errors import CostRasterKitError
from service.raster.lazy import LazyCostRaster

TILE = 512


def generate(path: Path, size: int = 40_000, seed: int = 7, res: float = 10.0, log=print) -> dict:
    """Write the ``size`` x ``size`` terrain (kept if already there, complete)."""
    path = Path(path)
    if path.exists():
        with rasterio.open(path) as src:
            if src.width == size and src.tags().get("BENCH_SEED") == str(seed):
                return {"path": str(path), "reused": True, "bytes": path.stat().st_size}
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial.tif")
    profile = {
        "driver": "GTiff",
        "width": size,
        "height": size,
        "count": 1,
        "dtype": "uint8",
        "crs": "EPSG:3006",
        "transform": Affine(res, 0, 300_000.0, 0, -res, 6_800_000.0),
        "tiled": True,
        "blockxsize": TILE,
        "blockysize": TILE,
        "compress": "deflate",
        "predictor": 2,
        "zlevel": 6,
        "bigtiff": "if_safer",
    }
    segs = road_segments(size, seed)
    began = time.perf_counter()
    with rasterio.Env(GDAL_NUM_THREADS="ALL_CPUS"), rasterio.open(partial, "w", **profile) as dst:
        dst.update_tags(BENCH_SEED=str(seed), COSTRASTERKIT_MAX_COST="90")
        for row in range(0, size, TILE):
            h = min(TILE, size - row)
            dst.write(
                terrain_window(row, 0, h, size, size, seed, segs)[None],
                window=Window(0, row, size, h),
            )
            if row // TILE % 10 == 0:
                done = (row + h) / size
                spent = time.perf_counter() - began
                log(f"  cog: {done:.0%} written, {spent:.0f} s (~{spent / done:.0f} s total)")
        written = time.perf_counter() - began
        factors = [2**k for k in range(1, int(math.log2(size / TILE)) + 1)]
        dst.build_overviews(factors, Resampling.nearest)
    partial.rename(path)
    total = time.perf_counter() - began
    return {
        "path": str(path),
        "reused": False,
        "bytes": path.stat().st_size,
        "write_s": written,
        "overviews_s": total - written,
        "total_s": total,
        "overviews": factors,
    }


def route_queries(
    path: Path,
    lengths=(100, 300, 1000, 3000, 6000),
    seed: int = 3,
    window_max_cells: int = 36_000_000,
    log=print,
) -> list[dict]:
    """Routes of about ``lengths`` cells (diagonal offsets) from seeded passable starts."""
    raster = LazyCostRaster(Path(path), "big", 90, window_max_cells)
    rows, cols = raster.shape
    rng = np.random.default_rng(seed)
    out = []
    for length in lengths:
        for _ in range(100):  # find passable endpoints
            r, c = (int(v) for v in rng.integers(length, rows - length, size=2))
            a, b = (r, c), (r + length // 2, c + length)
            piece = raster.piece((min(a[0], b[0]), max(a[0], b[0]) + 1, a[1], b[1] + 1))
            if not piece.no_go[0, 0] and not piece.no_go[-1, -1]:
                break
        before = (raster.windows_read, raster.cells_read)
        began = time.perf_counter()
        try:
            (piece, found), rss, _ = peak_memory(lambda a=a, b=b: raster.least_cost(a, b, False))
        except CostRasterKitError as exc:
            row = {
                "length": length,
                "code": exc.code,
                "detail": exc.detail,
                "seconds": time.perf_counter() - began,
            }
        else:
            row = {
                "length": length,
                "seconds": time.perf_counter() - began,
                "cost": found.cost,
                "path_cells": len(found.cells),
                "attempts": found.attempts,
                "expanded": found.expanded,
                "window": list(found.window),
                "peak_rss": rss,
            }
        row["windows_read"] = raster.windows_read - before[0]
        row["cells_read"] = raster.cells_read - before[1]
        row["share_of_raster"] = row["cells_read"] / (rows * cols)
        log(
            f"  cog route ~{length} cells: "
            + ", ".join(
                f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                for k, v in row.items()
                if k in ("seconds", "attempts", "cells_read", "code", "peak_rss")
            )
        )
        out.append(row)
    return out
