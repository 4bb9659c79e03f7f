"""Picture times on the default raster (median of several runs), sampling beside its reference.

    PYTHONPATH=. python bench/bench_pictures.py [--runs 7]

preview.png at the default size (with and without legend) and at the largest size the
raster's aspect allows; the worst-cell sampling against the per-pixel reference
(service/render/reference.py) on the same frame, with the ratio; a route picture.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from service.ops.options import Limits, RouteOptions
from service.raster.files import load_raster
from service.render import preview
from service.render.frame import sample_shades
from service.render.reference import reference_shades
from service.render.route import route_png

RASTER = Path(__file__).resolve().parents[1] / "rasters" / "goteborg.tif"
START, DESTINATION = [314575.0, 6405775.0], [319575.0, 6395775.0]


def median_ms(runs: int, fn, *args, **kwargs) -> float:
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        fn(*args, **kwargs)
        times.append(time.perf_counter() - started)
    return 1000 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    runs = parser.parse_args().runs
    raster = load_raster(RASTER)
    for width, legend in ((None, True), (None, False), (2350, False)):
        frame = preview.plan(raster, width)
        render = median_ms(runs, preview.render, raster, frame, legend)
        sample = median_ms(runs, sample_shades, raster, frame)
        print(
            f"preview {frame.width}x{frame.height} legend={legend}: {render:.0f} ms "
            f"(sampling {sample:.0f} ms)"
        )
    frame = preview.plan(raster, 200)
    ours = median_ms(runs, sample_shades, raster, frame)
    reference = median_ms(max(1, runs // 2), reference_shades, raster, frame)
    assert (sample_shades(raster, frame) == reference_shades(raster, frame)).all()
    print(
        f"sampling {frame.width}x{frame.height}: {ours:.1f} ms, per-pixel reference "
        f"{reference:.0f} ms, ratio {reference / ours:.0f}x"
    )
    route_png(
        raster, START, DESTINATION, RouteOptions(), Limits(), max_speed_mps=4, epsilon_m=50
    )  # compile kernels
    route = median_ms(runs, route_png, raster, START, DESTINATION, max_speed_mps=4, epsilon_m=50)
    print(f"route picture with way points (11 km route): {route:.0f} ms")


if __name__ == "__main__":
    main()
