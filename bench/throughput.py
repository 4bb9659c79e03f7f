"""``python -m bench.throughput``: our share of a request, measured against bare FastAPI.

In one run, on the same request shape (a single ``POST /rasters/goteborg/resistance`` of
units walking toward their destinations, each step starting where the last ended, over
8 keep-alive connections by :mod:`bench.loadgen`):

* the bare FastAPI app of :mod:`bench.bare_app` (pydantic body, async handler, small
  JSON answer), one process; and the same with FastAPI's OpenTelemetry look-up off, as
  the service has it by default;
* ``costrasterkit serve``, one process (the units' trees warm: every step after the
  first is read off the reuse cache);
* ``costrasterkit serve --workers 2``, when this version's ``serve`` has ``--workers``;
* a batch of 1000 units per simulation step (``/resistance/batch``), per step once warm.

The three servers run side by side and are measured in alternation, ``--runs`` times each;
the figures are medians and the ratio is ours / bare.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import httpx

from bench import http
from bench.engine import GOTEBORG
from bench.measure import ms

REPO = http.REPO


class BareProcess:
    """``uvicorn bench.bare_app:app`` on a free loopback port, in a child process."""

    def __init__(self, env: dict | None = None) -> None:
        self.env = env or {}

    def __enter__(self) -> BareProcess:
        self.port = http._free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "bench.bare_app:app", "--port", str(self.port)]
            + ["--no-access-log", "--log-level", "warning"],
            env={**os.environ, "PYTHONPATH": str(REPO), **self.env},
            cwd=REPO,
        )
        deadline = time.perf_counter() + 60
        while time.perf_counter() < deadline:
            try:
                httpx.get(f"{self.url}/docs", timeout=2)
                return self
            except httpx.TransportError:
                time.sleep(0.05)
        raise RuntimeError("the bare app did not start")

    def __exit__(self, *exc) -> None:
        self.proc.terminate()
        self.proc.wait(10)


def has_workers_option() -> bool:
    """Whether this version's ``costrasterkit serve`` takes ``--workers`` (processes)."""
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", "serve", "--help"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    ).stdout
    return "--workers" in out


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, all its threads (Linux ``/proc``)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def walking_rate(url: str, bodies: list[dict], requests: int, pid: int | None = None) -> dict:
    """Requests/s of units walking, and the server's CPU microseconds per request.

    The CPU figure does not depend on what else the machine runs (the rate does, and
    on a shared two-core machine it swings by a factor of two from run to run).
    """
    before = cpu_seconds(pid) if pid else 0.0
    got = http.requests_per_second(url, "goteborg", bodies, requests)
    assert got["failures"] == 0, got
    cpu_us = (cpu_seconds(pid) - before) / requests * 1e6 if pid else None
    return {"per_second": got["per_second"], "cpu_us": cpu_us}


def _median(runs: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def _rates(runs: list[dict]) -> str:
    each = ", ".join(f"{r['per_second']:,.0f}" for r in runs)
    return f"{_median(runs, 'per_second'):,.0f}/s [{_median(runs, 'cpu_us'):.0f} us] (runs {each})"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.throughput", description=__doc__)
    p.add_argument("--requests", type=int, default=4000, help="requests per run")
    p.add_argument("--runs", type=int, default=5, help="alternating runs of each server")
    p.add_argument("--units", type=int, default=300, help="units walking")
    p.add_argument("--batch-steps", type=int, default=6, help="1000-unit batch steps")
    p.add_argument("--json", help="also write the figures here")
    args = p.parse_args(argv)

    from service.raster.files import load_raster

    raster = load_raster(GOTEBORG)
    walking = http.units(raster, args.units, seed=1)
    out: dict = {"requests": args.requests, "runs": args.runs, "connections": 8}
    quiet_env = {"BARE_APP_TELEMETRY": "off"}
    with (
        BareProcess() as bare,
        BareProcess(quiet_env) as quiet,
        http.ServerProcess(GOTEBORG.parent) as ours,
    ):
        for name in httpx.get(f"{ours.url}/rasters").json():
            ours.wait_preprocessed(name["name"])  # no landmark build beside the load
        walking_rate(ours.url, walking, len(walking))  # first steps: one search per unit
        walking_rate(bare.url, walking, 500)  # warm the bare ones' code paths
        walking_rate(quiet.url, walking, 500)
        runs: dict[str, list] = {"bare": [], "bare_no_telemetry": [], "ours": []}
        servers = {"bare": bare, "bare_no_telemetry": quiet, "ours": ours}
        for _ in range(args.runs):
            for key, server in servers.items():
                runs[key].append(walking_rate(server.url, walking, args.requests, server.proc.pid))
        out.update(runs)
        rate = {k: _median(v, "per_second") for k, v in runs.items()}
        cpu = {k: _median(v, "cpu_us") for k, v in runs.items()}
        out["ratio"] = rate["ours"] / rate["bare"]
        out["cpu_ratio"] = cpu["bare"] / cpu["ours"]
        out["ratio_no_telemetry"] = rate["ours"] / rate["bare_no_telemetry"]
        print(
            f"single POST /rasters/goteborg/resistance, units walking, 8 keep-alive "
            f"connections, median of {args.runs} x {args.requests} (server CPU per request "
            f"in brackets):\n"
            f"  bare FastAPI, 1 process:  {_rates(runs['bare'])}\n"
            f"  the same, FastAPI's OpenTelemetry off: {_rates(runs['bare_no_telemetry'])}\n"
            f"  costrasterkit, 1 process: {_rates(runs['ours'])}\n"
            f"  ours / bare: {out['ratio']:.2f} in requests/s, {out['cpu_ratio']:.2f} in CPU "
            f"per request ({cpu['bare']:.0f} / {cpu['ours']:.0f} us); against the bare app "
            f"with OpenTelemetry off (as ours is by default): {out['ratio_no_telemetry']:.2f}, "
            f"{cpu['bare_no_telemetry'] / cpu['ours']:.2f} ({cpu['bare_no_telemetry']:.0f} us)",
            flush=True,
        )
        fleet = http.units(raster, 1000, seed=3)
        batch = http.batch_steps(ours.url, "goteborg", fleet, args.batch_steps)
        out["batch"] = batch
        print(
            f"batch of {batch['units']} units per step: first {ms(batch['first_s'])}, then "
            f"median {ms(batch['later_median_s'])} "
            f"({', '.join(ms(t) for t in batch['later_s'])})",
            flush=True,
        )
    if has_workers_option():
        with http.ServerProcess(GOTEBORG.parent, env={"COSTRASTERKIT_WORKERS": "2"}) as two:
            for name in httpx.get(f"{two.url}/rasters").json():
                two.wait_preprocessed(name["name"])
            walking_rate(two.url, walking, 2 * len(walking))
            runs = [walking_rate(two.url, walking, args.requests) for _ in range(args.runs)]
            out["ours_2_processes"] = runs
            print(f"  costrasterkit, 2 processes: {_median(runs, 'per_second'):,.0f}/s", flush=True)
    else:
        out["ours_2_processes"] = None
        print("  costrasterkit, 2 processes: skipped (this serve has no --workers)", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
