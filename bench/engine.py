"""Route engines side by side: ours (ALT, plain A*) against scikit-image, same rasters.

Queries per raster: corner to corner (the passable cells nearest two opposite corners,
in one region), pairs a tenth of the diagonal apart, and seeded random pairs. Our
figures are medians of ``runs`` runs; ``route_through_array`` runs once per pair (it
takes seconds to tens of seconds each) and is compared in its own mode
(``corner_cutting``), where the costs must agree to 1e-9.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage
from skimage.graph import route_through_array

from bench.measure import peak_memory, timed
from bench.terrain import terrain
from service.engine import astar
from service.engine.grid import Grid
from service.engine.landmarks import Landmarks, build_landmarks
from service.engine.route import find_path
from service.raster.files import load_raster, with_elevation

REPO = Path(__file__).resolve().parents[1]
GOTEBORG = REPO / "rasters" / "goteborg.tif"


@dataclass
class Case:
    """One raster to benchmark on, with its connectivity labels."""

    name: str
    grid: Grid
    sampling: tuple[float, float]
    labels4: np.ndarray
    labels8: np.ndarray
    landmarks: Landmarks | None = None
    prep: dict = field(default_factory=dict)
    elevation: np.ndarray | None = None  # ground heights (m), where known

    @property
    def cells(self) -> int:
        return int(self.grid.codes.size)


def _lut(max_cost: int = 90) -> np.ndarray:
    lut = np.full(256, np.inf)
    lut[:max_cost] = 1.0 / (1.0 - np.arange(max_cost) / max_cost)
    return lut


def _case(name: str, codes: np.ndarray, lut: np.ndarray, res: float) -> Case:
    passable = np.isfinite(lut)[codes]
    labels4 = ndimage.label(passable)[0].astype(np.int32)
    labels8 = ndimage.label(passable, structure=np.ones((3, 3)))[0].astype(np.int32)
    return Case(name, Grid(codes, lut), (res, res), labels4, labels8)


def terrain_case(size: int = 4096, seed: int = 7, res: float = 10.0) -> Case:
    began = time.perf_counter()
    case = _case(f"terrain{size}", terrain(size, seed), _lut(), res)
    case.prep["generate_s"] = time.perf_counter() - began
    return case


def goteborg_case() -> Case:
    raster = with_elevation(load_raster(GOTEBORG), GOTEBORG)  # (its layer stack's)
    case = _case("goteborg", raster.codes, raster.lut, raster.res_x)
    case.elevation = raster.elevation
    return case


def preprocess(case: Case, count: int = 8) -> None:
    """Build the landmark tables, measuring time and peak memory."""
    began = time.perf_counter()
    marks, rss, traced = peak_memory(
        lambda: build_landmarks(case.grid, case.sampling, case.labels8, count)
    )
    case.landmarks = marks
    case.prep.update(
        seconds=time.perf_counter() - began,
        peak_rss=rss,
        peak_traced=traced,
        table_bytes=marks.nbytes if marks else 0,
        landmarks=marks.count if marks else 0,
    )


# -- query sets ---------------------------------------------------------------------


def _largest_region(case: Case) -> np.ndarray:
    sizes = np.bincount(case.labels4.ravel())
    sizes[0] = 0
    return case.labels4 == int(sizes.argmax())


def corner_pair(case: Case) -> tuple[tuple[int, int], tuple[int, int]]:
    """The cells of the largest region nearest the top-left and bottom-right corners."""
    cells = np.argwhere(_largest_region(case))
    rows, cols = case.grid.shape
    a = cells[np.argmin(cells[:, 0] + cells[:, 1])]
    b = cells[np.argmin((rows - 1 - cells[:, 0]) + (cols - 1 - cells[:, 1]))]
    return tuple(int(v) for v in a), tuple(int(v) for v in b)


def random_pairs(case: Case, count: int, seed: int, distance: float | None = None):
    """Seeded pairs in one region; ``distance`` (cells) fixes how far apart they are."""
    rng = np.random.default_rng(seed)
    region = _largest_region(case)
    cells = np.argwhere(region)
    rows, cols = case.grid.shape
    pairs = []
    while len(pairs) < count:
        a = cells[rng.integers(len(cells))]
        if distance is None:
            b = cells[rng.integers(len(cells))]
        else:
            angle = rng.uniform(0, 2 * math.pi)
            b = np.rint(a + distance * np.array([math.sin(angle), math.cos(angle)])).astype(int)
            if not (0 <= b[0] < rows and 0 <= b[1] < cols) or not region[tuple(b)]:
                continue
        if tuple(a) != tuple(b):
            pairs.append((tuple(int(v) for v in a), tuple(int(v) for v in b)))
    return pairs


# -- engines ------------------------------------------------------------------------


def rta(case: Case, start, dest):
    """scikit-image's route, cost in map units (square pixels), with its peak memory."""
    finite = case.grid.lut.copy()
    finite[np.isinf(finite)] = 1e12  # scikit-image cannot take inf; never chosen
    costs = finite[case.grid.codes]
    began = time.perf_counter()
    (_, cost), rss, traced = peak_memory(
        lambda: route_through_array(costs, start, dest, fully_connected=True, geometric=True)
    )
    return {
        "seconds": time.perf_counter() - began,
        "cost": float(cost) * case.sampling[0],
        "peak_rss": rss,
        "peak_traced": traced,
    }


def ours(case: Case, ws, start, dest, corner_cutting, runs, tables=True, heuristic=True):
    marks = case.landmarks if tables else None
    got = timed(
        lambda: find_path(
            case.grid,
            start,
            dest,
            case.sampling,
            corner_cutting,
            landmarks=marks,
            heuristic=heuristic,
            workspace=ws,
        ),
        runs,
    )
    return {
        "seconds": got.median,
        "cost": got.value.cost,
        "expanded": got.value.expanded,
        "cells": len(got.value.cells),
    }


def run_queries(
    case: Case,
    kind: str,
    pairs,
    runs: int = 3,
    rta_pairs: int | None = None,
    astar_pairs: int | None = None,
    log=print,
) -> dict:
    """ALT (both modes), plain A* and route_through_array on each pair of one kind."""
    ws = astar.Workspace(case.cells)
    rows = []
    for i, (start, dest) in enumerate(pairs):
        row = {
            "start": start,
            "dest": dest,
            "alt": ours(case, ws, start, dest, False, runs),
            "alt_cc": ours(case, ws, start, dest, True, runs),
        }
        if astar_pairs is None or i < astar_pairs:
            row["astar_cc"] = ours(case, ws, start, dest, True, 1, tables=False)
        if rta_pairs is None or i < rta_pairs:
            row["rta"] = rta(case, start, dest)
        rows.append(row)
        log(f"  {case.name} {kind} {i + 1}/{len(pairs)}: {_line(row)}")
    return {"kind": kind, "pairs": rows, "summary": summarise(rows)}


def _line(row: dict) -> str:
    parts = [f"alt {row['alt_cc']['seconds'] * 1e3:.1f} ms ({row['alt_cc']['expanded']} exp)"]
    if "astar_cc" in row:
        parts.append(f"A* {row['astar_cc']['seconds'] * 1e3:.0f} ms")
    if "rta" in row:
        parts.append(
            f"rta {row['rta']['seconds']:.2f} s, x{ratio(row):.0f}, "
            f"rel.diff {relative_difference(row):.1e}"
        )
    return "; ".join(parts)


def ratio(row: dict) -> float:
    return row["rta"]["seconds"] / row["alt_cc"]["seconds"]


def relative_difference(row: dict) -> float:
    return abs(row["alt_cc"]["cost"] - row["rta"]["cost"]) / row["rta"]["cost"]


def summarise(rows: list[dict]) -> dict:
    def med(key, sub="seconds", data=rows):
        values = [r[key][sub] for r in data if key in r]
        return statistics.median(values) if values else None

    with_rta = [r for r in rows if "rta" in r]
    out = {
        "pairs": len(rows),
        "alt_s": med("alt"),
        "alt_cc_s": med("alt_cc"),
        "astar_cc_s": med("astar_cc"),
        "alt_expanded": med("alt_cc", "expanded"),
        "astar_expanded": med("astar_cc", "expanded"),
        "path_cells": med("alt_cc", "cells"),
    }
    if with_rta:
        out.update(
            rta_pairs=len(with_rta),
            rta_s=med("rta", data=with_rta),
            alt_cc_s_same_pairs=med("alt_cc", data=with_rta),
            ratio_median=statistics.median(ratio(r) for r in with_rta),
            ratio_min=min(ratio(r) for r in with_rta),
            max_relative_difference=max(relative_difference(r) for r in with_rta),
            rta_peak_rss=max(r["rta"]["peak_rss"] for r in with_rta),
        )
    modes = [r for r in rows if "astar_cc" in r]
    if modes:
        out["alt_vs_astar_max_relative_difference"] = max(
            abs(r["alt_cc"]["cost"] - r["astar_cc"]["cost"]) / r["astar_cc"]["cost"] for r in modes
        )
    return out


def search_memory(case: Case, start, dest) -> dict:
    """Peak memory of one corner-to-corner search in a fresh workspace (pages it touches)."""
    ws_bytes = astar.Workspace(case.cells).nbytes

    def search():
        ws = astar.Workspace(case.cells)
        return find_path(
            case.grid, start, dest, case.sampling, False, landmarks=case.landmarks, workspace=ws
        )

    _, rss, traced = peak_memory(search)
    return {"peak_rss": rss, "peak_traced": traced, "workspace_allocated": ws_bytes}
