"""``python -m bench.run``: every benchmark in one process, printed with ratios, saved as JSON.

Sections (each can be skipped): ``engine`` (ours vs route_through_array on a generated
4096² terrain and the default Göteborg raster), ``steps`` (time-step walk, line and
way points of a typical unit), ``http`` (a real uvicorn: start-up, requests per second,
1000-unit batches), ``cog`` (a generated 40 000² tiled GeoTIFF read window by window).
``--smoke`` runs a 64 x 64 terrain only, in seconds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench import engine
from bench.measure import mib, ms, timed

OUT = Path(__file__).resolve().parent / "out"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m bench.run", description=__doc__)
    p.add_argument("--size", type=int, default=4096, help="side of the generated terrain")
    p.add_argument("--pairs", type=int, default=50, help="seeded random pairs per raster")
    p.add_argument(
        "--rta-pairs",
        type=int,
        default=50,
        help="random pairs route_through_array runs on (it takes seconds each)",
    )
    p.add_argument("--runs", type=int, default=3, help="runs per query of our engines")
    p.add_argument(
        "--skip", nargs="*", default=[], choices=["engine", "goteborg", "steps", "http", "cog"]
    )
    p.add_argument("--cog-size", type=int, default=40_000)
    p.add_argument("--cog-path", type=Path, default=OUT / "terrain40k.tif")
    p.add_argument("--requests", type=int, default=3000, help="single requests per run")
    p.add_argument("--out", type=Path, default=OUT / "results.json")
    p.add_argument("--smoke", action="store_true", help="a 64 x 64 terrain only")
    return p


def log(text: str) -> None:
    print(text, flush=True)


def engine_section(case: engine.Case, args) -> dict:
    engine.preprocess(case)
    prep = case.prep
    log(
        f"\n== {case.name}: {case.grid.shape[0]} x {case.grid.shape[1]} cells, "
        f"{np.isinf(case.grid.lut[case.grid.codes]).mean():.1%} NO-GO"
    )
    log(
        f"landmarks: {prep['landmarks']} in {prep['seconds']:.1f} s, tables "
        f"{mib(prep['table_bytes'])}, peak RSS during build {mib(prep['peak_rss'])}"
    )
    rows, cols = case.grid.shape
    diagonal = float(np.hypot(rows, cols))
    sets = {
        "corner to corner": [engine.corner_pair(case)],
        "tenth of diagonal": engine.random_pairs(case, 5, seed=11, distance=diagonal / 10),
        "random pairs": engine.random_pairs(case, args.pairs, seed=5),
    }
    results = {"prep": prep}
    for kind, pairs in sets.items():
        rta_pairs = args.rta_pairs if kind == "random pairs" else None
        results[kind] = engine.run_queries(
            case, kind, pairs, args.runs, rta_pairs, astar_pairs=5, log=log
        )
    results["search_memory"] = engine.search_memory(case, *sets["corner to corner"][0])
    return results


def print_engine(name: str, results: dict) -> None:
    log(f"\n{name}: ours (ALT) vs route_through_array (corner_cutting mode, same costs)")
    log(
        f"{'query':<20}{'ALT':>12}{'ALT default':>13}{'plain A*':>12}{'rta':>12}"
        f"{'ratio (median)':>16}{'exp ALT':>10}{'exp A*':>10}{'max rel.diff':>14}"
    )
    for kind in ("corner to corner", "tenth of diagonal", "random pairs"):
        s = results[kind]["summary"]
        astar_s = ms(s["astar_cc_s"]) if s["astar_cc_s"] is not None else "-"
        log(
            f"{kind:<20}{ms(s['alt_cc_s']):>12}{ms(s['alt_s']):>13}{astar_s:>12}"
            f"{ms(s.get('rta_s', float('nan'))):>12}{s.get('ratio_median', 0):>15.0f}x"
            f"{s['alt_expanded']:>10.0f}{s['astar_expanded'] or 0:>10.0f}"
            f"{s.get('max_relative_difference', float('nan')):>14.1e}"
        )
    mem = results["search_memory"]
    rta_rss = max(
        results[k]["summary"].get("rta_peak_rss", -1) for k in ("corner to corner", "random pairs")
    )
    log(
        f"peak memory of one corner-to-corner search: ours {mib(mem['peak_rss'])} RSS "
        f"(workspace allocated {mib(mem['workspace_allocated'])}, touched lazily); "
        f"route_through_array {mib(rta_rss)} RSS"
    )


def steps_section() -> dict:
    """A 60 s step of a unit at 4 m/s on Göteborg (about 5 cells) and a 2 km route."""
    from service.engine.line import straight_line_cells
    from service.engine.resistance import time_step_walk
    from service.engine.waypoints import safe_waypoints
    from service.raster.files import load_raster

    raster = load_raster(engine.GOTEBORG)
    start, dest = (600, 1150), (800, 1250)
    route = raster.router.path(start, dest, False)
    xy = raster.cell_centres(route.cells[:, 0], route.cells[:, 1])
    out = {
        "walk_60s": timed(
            lambda: time_step_walk(route.cells, raster.grid, raster.sampling, 4.0, 60.0), 2000
        ).median,
        "line": timed(lambda: straight_line_cells(start, dest), 2000).median,
        "waypoints": timed(lambda: safe_waypoints(route.cells, xy, 12.5, raster.no_go), 500).median,
        "route_cells": len(route.cells),
        "reuse_hit": timed(
            lambda: raster.router.path(tuple(route.cells[3]), dest, False), 500
        ).median,
    }
    log(
        f"\nper call, route of {out['route_cells']} cells: time-step walk (60 s) "
        f"{out['walk_60s'] * 1e6:.1f} us, straight line {out['line'] * 1e6:.1f} us, way "
        f"points {out['waypoints'] * 1e6:.1f} us, route read off a cached tree "
        f"{out['reuse_hit'] * 1e6:.1f} us"
    )
    return out


def http_section(args) -> dict:
    from bench import http
    from service.raster.files import load_raster

    raster = load_raster(engine.GOTEBORG)
    out = {}
    with http.ServerProcess(engine.GOTEBORG.parent) as server:
        out["healthz_s"] = server.ready_s
        out["preprocessed_s"] = server.wait_preprocessed("goteborg")
        log(
            f"\nstart-up: /healthz after {out['healthz_s']:.2f} s, landmark tables ready "
            f"after {out['preprocessed_s']:.2f} s"
        )
        walking = http.units(raster, 300, seed=1)
        http.requests_per_second(server.url, "goteborg", walking, 300)  # first steps
        runs = [
            http.requests_per_second(server.url, "goteborg", walking, args.requests)
            for _ in range(3)
        ]
        out["walking"] = runs
        out["walking_httpx"] = http.requests_per_second(
            server.url, "goteborg", walking, args.requests // 2, client="httpx"
        )
        cold = http.units(raster, 300, seed=2)
        out["cold"] = http.requests_per_second(server.url, "goteborg", cold, 300)
        rates = [r["per_second"] for r in runs]
        log(
            f"single resistance requests/s, units walking (8 keep-alive connections, "
            f"median of 3 x {args.requests}): {statistics.median(rates):,.0f} "
            f"(runs {', '.join(f'{r:,.0f}' for r in rates)}); the same with an httpx "
            f"client: {out['walking_httpx']['per_second']:,.0f}/s; first steps of new units "
            f"(a search each): {out['cold']['per_second']:,.0f}/s"
        )
        fleet = http.units(raster, 1000, seed=3)
        out["batch"] = http.batch_steps(server.url, "goteborg", fleet, 6)
        b = out["batch"]
        log(
            f"batch of {b['units']} units: first step {ms(b['first_s'])}, next steps "
            f"median {ms(b['later_median_s'])} ({', '.join(ms(t) for t in b['later_s'])}); "
            f"cache {b['route_cache']['hits']} hits / {b['route_cache']['misses']} misses"
        )
    return out


def cog_section(args) -> dict:
    from bench import cog

    log(f"\n== COG {args.cog_size} x {args.cog_size}")
    made = cog.generate(args.cog_path, args.cog_size, log=log)
    log(
        f"file {made['path']}: {mib(made['bytes'])}"
        + (
            " (reused)"
            if made["reused"]
            else f", written in {made['write_s']:.0f} s + overviews {made['overviews_s']:.0f} s"
        )
    )
    routes = cog.route_queries(args.cog_path, log=log)
    return {"file": made, "routes": routes}


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.smoke:
        args.size, args.pairs, args.rta_pairs, args.runs = 64, 3, 3, 1
        args.skip = ["goteborg", "steps", "http", "cog"]
    results: dict = {"argv": sys.argv[1:], "started": time.strftime("%Y-%m-%d %H:%M:%S")}
    from service.engine.warm import warm_up

    warm_up()  # numba kernels compiled or loaded before anything is timed
    if "engine" not in args.skip:
        case = engine.terrain_case(args.size)
        results["terrain"] = engine_section(case, args)
        print_engine(case.name, results["terrain"])
        del case
        if "goteborg" not in args.skip:
            results["goteborg"] = engine_section(engine.goteborg_case(), args)
            print_engine("goteborg", results["goteborg"])
    if "steps" not in args.skip:
        results["steps"] = steps_section()
    if "http" not in args.skip:
        results["http"] = http_section(args)
    if "cog" not in args.skip:
        results["cog"] = cog_section(args)
    out = args.out
    if args.smoke and out == parser().get_default("out"):
        out = Path(tempfile.gettempdir()) / "bench-smoke.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1, default=_plain))
    log(f"\nresults written to {out}")
    return 0


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(type(value).__name__)


if __name__ == "__main__":
    raise SystemExit(main())
