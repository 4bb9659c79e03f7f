"""The yardstick: a bare FastAPI app taking the resistance request's body shape.

Same framework, server and body validation as the service (pydantic model with the
same fields and constraints, an async handler), no rasters, no middleware: it answers
a small fixed JSON. ``bench/throughput.py`` runs it beside ``costrasterkit serve`` so the
share of a request that is ours shows as a ratio of the two rates.

    python -m uvicorn bench.bare_app:app --port 8001 --no-access-log

With ``BARE_APP_TELEMETRY=off`` it switches FastAPI's own OpenTelemetry off, as the
service does by default (``COSTRASTERKIT_OPENTELEMETRY``), so a run can show how much of
the difference that look-up is.
"""

from __future__ import annotations

import inspect
import os
from typing import Annotated, Literal

from fastapi import FastAPI
from pydantic import BaseModel, ConfigDict, Field

Finite = Annotated[float, Field(allow_inf_nan=False)]
Coordinate = tuple[Finite, Finite]


class Body(BaseModel):
    model_config = ConfigDict(extra="forbid")

    start: Coordinate
    destination: Coordinate
    crs: Annotated[str | None, Field(max_length=32)] = None
    corner_cutting: bool = False
    neighbours: Literal[8, 16] = 8
    slope_distance: bool = False
    time_step_s: Annotated[float, Field(gt=0, le=1_000_000.0, allow_inf_nan=False)]
    max_speed_mps: Annotated[float, Field(ge=0.001, le=1000.0, allow_inf_nan=False)]
    path: Literal["least_cost", "straight"] = "least_cost"
    then: list[Coordinate] = Field(default_factory=list, max_length=1000)


_QUIET = {"telemetry": {"tracing": False, "metrics": False, "logs": False}}
_OFF = os.environ.get("BARE_APP_TELEMETRY") == "off"
app = FastAPI(**(_QUIET if _OFF and "telemetry" in inspect.signature(FastAPI).parameters else {}))


@app.post("/rasters/{name}/resistance")
async def resistance(name: str, body: Body) -> dict:
    return {"raster": name, "position": list(body.start), "resistance": 0.25}
