"""A simulator's core loop through a real server: units stepped to arrival by feeding the
answer's ``position`` back, as SANDIS does.

N units (default 20) of three unit classes (``goteborg-infantry`` at 1.5 m/s,
``goteborg-tracked`` at 4 m/s, ``goteborg-wheeled`` at 8 m/s on the shipped rasters),
each with a seeded random start and destination on land, ask one 60 s time step at a
time until they arrive; once with single requests, once with one batch request per
class and step, and (``--client``) a few units through the Python 2.7 client under a
real ``python2.7``. Per mode it prints:

* *arrival ratio*: the time the unit took to arrive (the summed ``time_s``) over the
  first step's route ``travel_time_s``; a loop that stays exact gives 1 (re-planning
  from a point on the way may cut a corner: a little under 1, never over);
* *distance ratio*: the summed ``distance_m`` of all steps over the route's ``length_m``;
* *displacement share*: the steps whose straight displacement (new position - old)
  differs from ``distance_m`` by more than 1 cm. A step that bends round a corner is
  shorter in a straight line than along its path, so a few are expected even when the
  loop is exact; the distance ratio is the exact check. With ``--slope-distance`` (every
  route and step asks ``slope_distance: true``) ``distance_m`` is a 3-D length, so the
  share is also given against the *3-D* straight displacement (the planar displacement
  with the height difference between the two positions, each height bilinear between the
  four surrounding cell centres of the raster's elevation, clamped to the border
  centres; a NaN height at either end counts the step as level) and, the exact check,
  against the *3-D length of the polyline walked*: after the run, the route from the
  step's old position is asked again (the same request, so the same route), cut at the
  new position, and its length over the ground measured with
  ``slope_points.slope_polyline_length`` (the closed form the engine tests hold to
  numerical quadrature) on the grid raster's elevation;
* blocked units (a step reported ``blocked``) and stuck ones (``endpoint_no_go`` or
  ``no_route`` on a later step: the unit can never be re-planned).

Run: ``python -m bench.bench_simulator [--units 20] [--seed 7] [--client] [--slope-distance]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import time
from pathlib import Path

import httpx
import numpy as np

from bench.http import REPO, ServerProcess
from service.engine.slope_points import slope_polyline_length
from service.raster.files import load_raster, with_elevation

#: (raster, top speed m/s) of the three unit classes.
CLASSES = (("goteborg-infantry", 1.5), ("goteborg-tracked", 4.0), ("goteborg-wheeled", 8.0))
STEP_S = 60.0
CLIENT27 = Path(__file__).with_name("simulator_client27.py")


def pick_units(
    grid_raster, classes, count: int, seed: int, client, max_km: float, slope: bool = False
) -> list[dict]:
    """Seeded units on land (the largest region of ``grid_raster``) whose route the
    server can plan on their class's raster, with that route's time and length
    (``slope``: the route and every step ask ``slope_distance``)."""
    rng = np.random.default_rng(seed)
    labels = grid_raster.components(False)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == sizes.argmax())
    reach = max_km * 1000.0 / max(grid_raster.res_x, grid_raster.res_y)
    units: list[dict] = []
    while len(units) < count:
        raster, speed = classes[len(units) % len(classes)]
        a = cells[rng.integers(len(cells))]
        b = a + np.round(rng.uniform(-reach, reach, size=2)).astype(int)
        rows, cols = labels.shape
        if not (0 <= b[0] < rows and 0 <= b[1] < cols) or labels[tuple(b)] != labels[tuple(a)]:
            continue
        # a random point inside each cell, not its centre: a simulator's units are anywhere
        start = grid_raster.cell_centre(
            a[0] + rng.uniform(-0.5, 0.5), a[1] + rng.uniform(-0.5, 0.5)
        )
        dest = grid_raster.cell_centre(b[0] + rng.uniform(-0.5, 0.5), b[1] + rng.uniform(-0.5, 0.5))
        body = {"start": list(start), "destination": list(dest), "max_speed_mps": speed}
        if slope:
            body["slope_distance"] = True
        route = client.post(f"/rasters/{raster}/route", json=body).json()
        if "cost_m" not in route or route["cost_m"] <= 0:
            continue
        units.append(
            {
                "raster": raster,
                "speed": speed,
                "start": list(start),
                "destination": list(dest),
                "travel_time_s": route["travel_time_s"],
                "length_m": route["length_m"],
                "slope_distance": slope,
            }
        )
    return units


class Walk:
    """One unit's run: its position and what its steps reported."""

    def __init__(self, unit: dict) -> None:
        self.unit = unit
        self.position = list(unit["start"])
        self.time_s = self.distance_m = 0.0
        self.steps = self.off_steps = 0
        self.moves: list[list[float]] = []  # [x0, y0, x1, y1, distance_m] per step
        self.arrived = self.blocked = self.stuck = False
        self.error: str | None = None

    @property
    def active(self) -> bool:
        return not (self.arrived or self.stuck)

    def query(self) -> dict:
        q = {
            "start": self.position,
            "destination": self.unit["destination"],
            "time_step_s": STEP_S,
            "max_speed_mps": self.unit["speed"],
        }
        if self.unit.get("slope_distance"):
            q["slope_distance"] = True
        return q

    def take(self, answer: dict) -> None:
        """One step's answer (or error entry ``{"ok": False, "code": ...}``)."""
        if "code" in answer and "resistance" not in answer:
            self.stuck, self.error = True, answer["code"]
            return
        new = answer["position"]
        moved = math.hypot(new[0] - self.position[0], new[1] - self.position[1])
        self.off_steps += abs(moved - answer["distance_m"]) > 0.01
        self.moves.append([*self.position, *new, answer["distance_m"]])
        self.steps += 1
        self.time_s += answer["time_s"]
        self.distance_m += answer["distance_m"]
        self.blocked |= bool(answer["blocked"])
        self.position = list(new)
        if answer["reached_destination"]:
            self.arrived = True
        elif answer["distance_m"] == 0.0:  # no progress (blocked for good): give up
            self.stuck, self.error = True, "no_progress"

    def result(self) -> dict:
        u = self.unit
        return {
            "raster": u["raster"],
            "arrived": self.arrived,
            "arrival_ratio": self.time_s / u["travel_time_s"] if self.arrived else None,
            "distance_ratio": self.distance_m / u["length_m"] if self.arrived else None,
            "steps": self.steps,
            "off_steps": self.off_steps,
            "blocked": self.blocked,
            "stuck": self.stuck,
            "error": self.error,
            "moves": self.moves,
        }


def max_steps(unit: dict) -> int:
    return int(3 * unit["travel_time_s"] / STEP_S) + 10


def run_single(client, units: list[dict]) -> list[dict]:
    walks = [Walk(u) for u in units]
    for walk in walks:
        while walk.active and walk.steps < max_steps(walk.unit):
            out = client.post(f"/rasters/{walk.unit['raster']}/resistance", json=walk.query())
            walk.take(out.json())
    return [w.result() for w in walks]


def run_batch(client, units: list[dict]) -> list[dict]:
    walks = [Walk(u) for u in units]
    while True:
        active = [w for w in walks if w.active and w.steps < max_steps(w.unit)]
        if not active:
            break
        for raster in sorted({w.unit["raster"] for w in active}):
            mine = [w for w in active if w.unit["raster"] == raster]
            out = client.post(
                f"/rasters/{raster}/resistance/batch", json={"queries": [w.query() for w in mine]}
            ).json()
            for walk, answer in zip(mine, out["results"]):
                walk.take(answer)
    return [w.result() for w in walks]


def run_client27(url: str, units: list[dict]) -> list[dict] | None:
    """The same loop through the 2.7 client under ``python2.7`` (None if there is none)."""
    python = shutil.which("python2.7")
    if python is None:
        return None
    env = {**os.environ, "PYENV_VERSION": os.environ.get("PYENV_VERSION", "2.7.18")}
    job = {"url": url, "step_s": STEP_S, "units": units, "client": str(REPO / "client")}
    done = subprocess.run(
        [python, str(CLIENT27)],
        input=json.dumps(job),
        capture_output=True,
        text=True,
        env=env,
        check=True,
        timeout=1800,
    )
    return json.loads(done.stdout)


def spread(values: list[float]) -> str:
    if not values:
        return "-"
    return f"{min(values):.4f} / {statistics.median(values):.4f} / {max(values):.4f}"


class Heights:
    """Ground height at map points: bilinear between the four surrounding cell centres of
    a raster's elevation (clamped to the border centres), NaN where one of them is."""

    def __init__(self, raster) -> None:
        self.raster = raster
        self.z = np.asarray(raster.elevation, dtype=np.float64)

    def at(self, x: float, y: float) -> float:
        col, row = self.raster.fractional_cell(x, y)
        rows, cols = self.z.shape
        r = min(max(row - 0.5, 0.0), rows - 1.0)
        c = min(max(col - 0.5, 0.0), cols - 1.0)
        r0, c0 = min(int(r), max(rows - 2, 0)), min(int(c), max(cols - 2, 0))
        fr, fc = r - r0, c - c0
        q = self.z[r0 : r0 + 2, c0 : c0 + 2]
        if q.shape != (2, 2):  # a one-row or one-column raster
            return float(q.flat[0])
        top = q[0, 0] * (1 - fc) + q[0, 1] * fc
        bottom = q[1, 0] * (1 - fc) + q[1, 1] * fc
        return float(top * (1 - fr) + bottom * fr)


def off_3d(results: list[dict], heights: Heights) -> int:
    """Steps whose 3-D straight displacement differs from ``distance_m`` by > 1 cm."""
    off = 0
    for r in results:
        for x0, y0, x1, y1, d in r["moves"]:
            dz = heights.at(x1, y1) - heights.at(x0, y0)
            dz = 0.0 if math.isnan(dz) else dz
            off += abs(math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + dz * dz) - d) > 0.01
    return off


def walked_length(client, unit: dict, old, new, grid) -> float:
    """3-D length over the ground of the route from ``old`` (the unit's destination, its
    options) up to ``new``, which lies on it."""
    body = {"start": list(old), "destination": unit["destination"], "slope_distance": True}
    path = client.post(f"/rasters/{unit['raster']}/route", json=body).json()["path"]
    pts = np.array([grid.fractional_cell(x, y)[::-1] for x, y in path]) - 0.5
    x = np.array(grid.fractional_cell(*new)[::-1]) - 0.5
    best, cut = math.inf, len(pts) - 1
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        d = b - a
        t = min(max(float((x - a) @ d / (d @ d)), 0.0), 1.0) if d @ d else 0.0
        gap = float(np.hypot(*(a + t * d - x)))
        if gap < best:
            best, cut = gap, i
    line = np.vstack((pts[: cut + 1], [x]))
    return slope_polyline_length(line, grid.elevation, (grid.res_y, grid.res_x))


def off_walked(results: list[dict], units: list[dict], client, grid) -> int:
    """Steps whose ``distance_m`` differs from the 3-D length walked by > 1 cm."""
    off = 0
    for r, unit in zip(results, units):
        for x0, y0, x1, y1, d in r["moves"]:
            off += abs(walked_length(client, unit, (x0, y0), (x1, y1), grid) - d) > 0.01
    return off


def summarise(
    mode: str,
    results: list[dict],
    seconds: float,
    heights: Heights | None = None,
    walked: int | None = None,
) -> dict:
    arrived = [r for r in results if r["arrived"]]
    steps = sum(r["steps"] for r in results)
    off = sum(r["off_steps"] for r in results)
    off3 = None if heights is None else off_3d(results, heights)
    summary = {
        "mode": mode,
        "units": len(results),
        "arrived": len(arrived),
        "arrival_ratio": [r["arrival_ratio"] for r in arrived],
        "distance_ratio": [r["distance_ratio"] for r in arrived],
        "steps": steps,
        "off_steps": off,
        "off_steps_3d": off3,
        "off_steps_walked": walked,
        "blocked_units": sum(r["blocked"] for r in results),
        "stuck_units": sum(r["stuck"] for r in results),
        "stuck_codes": sorted({r["error"] for r in results if r["stuck"]}),
        "seconds": seconds,
    }
    if not steps:
        print(f"{mode:>8}: no steps")
        return summary
    against_3d = "" if off3 is None else f"against the 3-D displacement {off3}/{steps} "
    against_3d += "" if off3 is None else f"({off3 / steps:.1%}); "
    if walked is not None:
        against_3d += f"against the 3-D length walked {walked}/{steps} ({walked / steps:.1%}); "
    print(
        f"{mode:>8}: {len(arrived)}/{len(results)} arrived in {steps} steps ({seconds:.1f} s); "
        f"arrival / travel_time_s min/median/max {spread(summary['arrival_ratio'])}; "
        f"summed distance_m / length_m {spread(summary['distance_ratio'])}; "
        f"steps with |displacement - distance_m| > 1 cm: {off}/{steps} "
        f"({off / steps:.1%}); {against_3d}blocked units {summary['blocked_units']}, "
        f"stuck {summary['stuck_units']} {summary['stuck_codes'] or ''}"
    )
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--units", type=int, default=20)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument(
        "--max-km", type=float, default=3.0, help="largest start-destination offset"
    )
    parser.add_argument("--rasters", type=Path, default=REPO / "rasters")
    parser.add_argument("--grid", default="goteborg.tif", help="the raster units are placed on")
    parser.add_argument(
        "--classes",
        default=",".join(f"{r}:{s}" for r, s in CLASSES),
        help="raster:speed,... of the unit classes",
    )
    parser.add_argument("--client", action="store_true", help="also through the 2.7 client")
    parser.add_argument("--client-units", type=int, default=4)
    parser.add_argument(
        "--slope-distance",
        action="store_true",
        help="routes and steps with slope_distance (3-D lengths; the raster needs elevation)",
    )
    parser.add_argument("--out", type=Path, help="write the figures as JSON here")
    args = parser.parse_args(argv)
    classes = [(c.split(":")[0], float(c.split(":")[1])) for c in args.classes.split(",")]
    grid = load_raster(args.rasters / args.grid)
    heights = None
    if args.slope_distance:
        grid = with_elevation(grid, args.rasters / args.grid)
        if grid.elevation is None:
            parser.error(f"--slope-distance: {args.grid} has no elevation")
        heights = Heights(grid)
    figures = {}
    with ServerProcess(args.rasters) as server, httpx.Client(base_url=server.url, timeout=120) as c:
        units = pick_units(
            grid, classes, args.units, args.seed, c, args.max_km, args.slope_distance
        )
        print(
            f"{len(units)} units on {', '.join(r for r, _ in classes)}; routes "
            f"{spread([u['travel_time_s'] for u in units])} s (min/median/max); "
            f"steps of {STEP_S:g} s" + (", slope_distance" if args.slope_distance else "")
        )
        for mode, run in (("single", run_single), ("batch", run_batch)):
            began = time.perf_counter()
            results = run(c, units)
            seconds = time.perf_counter() - began
            walked = None if heights is None else off_walked(results, units, c, grid)
            figures[mode] = summarise(mode, results, seconds, heights, walked)
        if args.client:
            began = time.perf_counter()
            results = run_client27(server.url, units[: args.client_units])
            if results is None:
                print("  client: no python2.7 found, skipped")
            else:
                seconds = time.perf_counter() - began
                walked = None if heights is None else off_walked(results, units, c, grid)
                figures["client27"] = summarise("client27", results, seconds, heights, walked)
    if args.out:
        args.out.write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
