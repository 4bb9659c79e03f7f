"""Build time for the whole Göteborg SRTM tile at 25 m, by stage (median of several runs).

    PYTHONPATH=. python bench/bench_build.py [--runs 5] [--resolution 25]

Stages: reprojecting the DEM onto the grid, Horn's slope, composing the thesis recipe and
each shipped profile, writing the GeoTIFF; then the whole `costrasterkit build` and the
start-up cost of a layer stack (read + compose per profile). Horn's slope runs beside a
scipy.ndimage reference on the same heights (equal to 1e-9 degrees) with the ratio.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

from service.build import (
    THESIS,
    build_cost_raster,
    build_layers,
    compose,
    horn_slope_deg,
    load_profile,
    read_stack,
    write_cost_raster,
    write_stack,
)

REPO = Path(__file__).resolve().parents[1]
DEM = REPO / "rasters" / "source" / "N57E011.hgt.zip"
PROFILES = sorted((REPO / "rasters" / "profiles").glob("*.toml"))


def reference_horn(z: np.ndarray, res: float) -> np.ndarray:
    """Horn's slope with scipy.ndimage.correlate (edge mode 'nearest' = replicated border)."""
    kx = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]]) / (8 * res)
    ky = np.array([[-1, -2, -1], [0, 0, 0], [1, 2, 1]]) / (8 * res)
    dx = ndimage.correlate(z, kx, mode="nearest")
    dy = ndimage.correlate(z, ky, mode="nearest")
    slope = np.degrees(np.arctan(np.hypot(dx, dy)))
    slope[np.isnan(z)] = np.nan
    return slope


def median_s(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--resolution", type=float, default=25.0)
    args = parser.parse_args()
    runs, res = args.runs, args.resolution
    grid_args = {"dem_path": str(DEM), "crs": "EPSG:3006", "resolution_m": res}
    profiles = [load_profile(p) for p in PROFILES]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        layers = build_layers(**grid_args)
        rows, cols = layers.grid.shape
        print(
            f"Göteborg tile N57E011 at {res:g} m: {rows} x {cols} = {rows * cols:,} cells, "
            f"median of {runs} runs"
        )
        z = layers.elevation
        ours = median_s(lambda: horn_slope_deg(z, res, res), runs)
        ref = median_s(lambda: reference_horn(z, res), runs)
        a, b = horn_slope_deg(z, res, res), reference_horn(z, res)
        assert np.allclose(a, b, atol=1e-9, rtol=0, equal_nan=True)
        stages = {
            "reproject DEM (build_layers)": median_s(lambda: build_layers(**grid_args), runs),
            "Horn slope, ours (NumPy)": ours,
            "Horn slope, scipy.ndimage ref": ref,
        }
        for profile in [THESIS, *profiles]:

            def fresh_compose(p=profile):
                layers._slope = None  # include the slope, as a fresh build does
                compose(layers, p)

            stages[f"compose {profile.name}"] = median_s(fresh_compose, runs)
        stages["write GeoTIFF (thesis)"] = median_s(
            lambda: write_cost_raster(out / "w.tif", layers, THESIS), runs
        )
        stages["whole build (thesis)"] = median_s(
            lambda: build_cost_raster(out / "g.tif", **grid_args), runs
        )
        write_stack(out / "g.layers", layers)

        def start_up():
            stack = read_stack(out / "g.layers")
            for p in profiles:
                compose(stack, p)

        stages[f"stack start-up ({len(profiles)} profiles)"] = median_s(start_up, runs)
    width = max(map(len, stages))
    for name, seconds in stages.items():
        print(f"  {name:<{width}}  {seconds * 1000:8.1f} ms")
    print(f"  Horn: scipy reference / ours = {ref / ours:.2f}")


if __name__ == "__main__":
    main()
