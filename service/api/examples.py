"""Request examples for the OpenAPI page; they work as they stand on rasters/goteborg.tif.

Two points on land north-east of Göteborg, ~11 km apart, in SWEREF 99 TM (EPSG:3006).
"""

from typing import Any

START: Any = [314575.0, 6405775.0]
DESTINATION: Any = [319575.0, 6395775.0]
RASTER = "goteborg"

EXAMPLE: dict[str, Any] = {
    "resistance": {
        "start": START,
        "destination": DESTINATION,
        "time_step_s": 60,
        "max_speed_mps": 4,
        "path": "least_cost",
    },
    "route": {"start": START, "destination": DESTINATION, "max_speed_mps": 4},
    "waypoints": {"start": START, "destination": DESTINATION, "epsilon_m": 12.5},
    "line": {"start": START, "destination": DESTINATION},
    "path_check": {"waypoints": [START, [317000.0, 6400000.0], DESTINATION], "max_speed_mps": 4},
    "viewshed": {"observers": [{"point": [316575.0, 6400775.0], "range_m": 3000}]},
    "route_objective": {
        "start": START,
        "destination": DESTINATION,
        "max_speed_mps": 4,
        "objective": {
            "time": 1,
            "exposure": {"weight": 5, "observers": [{"point": [316575.0, 6400775.0]}]},
        },
    },
    "resistance_objective": {
        "start": START,
        "destination": DESTINATION,
        "time_step_s": 60,
        "max_speed_mps": 4,
        "objective": {
            "time": 1,
            "exposure": {"weight": 5, "observers": [{"point": [316575.0, 6400775.0]}]},
        },
    },
    "concealed": {
        "start": START,
        "destination": DESTINATION,
        "max_speed_mps": 4,
        "observers": [{"point": [316575.0, 6400775.0], "range_m": 3000}],
    },
}

#: Query-string forms of the same, for the GET endpoints.
QUERY_START = "314575,6405775"
QUERY_DESTINATION = "319575,6395775"
