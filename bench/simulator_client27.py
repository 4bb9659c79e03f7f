"""The simulator loop of :mod:`bench.bench_simulator` through the one-file client, run
under Python 2.7 (and 3): a JSON job on stdin, one result per unit as JSON on stdout.

Kept to what Python 2.7.5 parses: no f-strings, no keyword-only arguments.
"""

from __future__ import division, print_function  # noqa: UP010 - read by Python 2.7

import json
import math
import os
import sys


def walk(client, api_error, unit, step_s):
    position = list(unit["start"])
    limit = int(3 * unit["travel_time_s"] / step_s) + 10
    result = {
        "raster": unit["raster"],
        "arrived": False,
        "steps": 0,
        "off_steps": 0,
        "blocked": False,
        "stuck": False,
        "error": None,
        "moves": [],
    }
    used = travelled = 0.0
    while result["steps"] < limit:
        try:
            answer = client.resistance(
                unit["raster"],
                position,
                unit["destination"],
                step_s,
                unit["speed"],
                slope_distance=True if unit.get("slope_distance") else None,
            )
        except api_error as exc:
            result["stuck"], result["error"] = True, exc.code
            break
        new = answer["position"]
        moved = math.hypot(new[0] - position[0], new[1] - position[1])
        result["off_steps"] += int(abs(moved - answer["distance_m"]) > 0.01)
        result["steps"] += 1
        result["moves"].append([position[0], position[1], new[0], new[1], answer["distance_m"]])
        used += answer["time_s"]
        travelled += answer["distance_m"]
        result["blocked"] = result["blocked"] or bool(answer["blocked"])
        position = list(new)
        if answer["reached_destination"]:
            result["arrived"] = True
            break
        if answer["distance_m"] == 0.0:
            result["stuck"], result["error"] = True, "no_progress"
            break
    arrived = result["arrived"]
    result["arrival_ratio"] = used / unit["travel_time_s"] if arrived else None
    result["distance_ratio"] = travelled / unit["length_m"] if arrived else None
    return result


def main():
    job = json.loads(sys.stdin.read())
    here = os.path.dirname(os.path.abspath(__file__))  # bench/http.py is no http package
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    sys.path.insert(0, job["client"])
    import costrasterkit

    client = costrasterkit.Client(job["url"], timeout=120)
    results = [walk(client, costrasterkit.APIError, unit, job["step_s"]) for unit in job["units"]]
    sys.stdout.write(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
