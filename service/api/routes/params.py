"""Query-string parameters the GET forms share, and how their text becomes body fields."""

from __future__ import annotations

from typing import Annotated

from fastapi import Query

from service.api.examples import QUERY_DESTINATION, QUERY_START
from service.api.schemas.common import Format

StartQ = Annotated[
    str,
    Query(
        description="x,y (or lon,lat / col,row with crs)", examples=[QUERY_START], max_length=100
    ),
]
DestQ = Annotated[
    str,
    Query(
        description="x,y (or lon,lat / col,row with crs)",
        examples=[QUERY_DESTINATION],
        max_length=100,
    ),
]
CrsQ = Annotated[str | None, Query(description="EPSG:4326, pixel, or omit", max_length=32)]
SpeedQ = Annotated[float | None, Query(description="unit top speed (m/s)", examples=[4.0])]
CutQ = Annotated[bool, Query(description="allow diagonal squeeze between NO-GO cells")]
FormatQ = Annotated[Format, Query(description="json, geojson, or png (a picture)")]
NeighboursQ = Annotated[int, Query(description="8, or 16 with knight's moves")]
SlopeQ = Annotated[bool, Query(description="3-D step lengths over the raster's elevation")]
AltQ = Annotated[int, Query(description="routes wanted, 1..5", examples=[3])]
StretchQ = Annotated[float, Query(description="largest cost / optimum", examples=[1.3])]
SharedQ = Annotated[float, Query(description="largest shared share of length, 0..1")]
CorridorQ = Annotated[int, Query(description="cells either side counted as shared")]
SnapQ = Annotated[bool, Query(description="snap an endpoint in NO-GO or a cut-off region")]
SnapMaxQ = Annotated[float | None, Query(description="farthest snap (m); default 3 cells")]


def pair(text: str) -> list[str]:
    """``"x,y"`` -> ``["x", "y"]``; pydantic then checks they are finite numbers."""
    return [part.strip() for part in text.split(",")]


def points_of(text: str | None) -> list[list[str]]:
    """``"x,y;x,y"`` -> ``[["x", "y"], ["x", "y"]]`` (empty for none)."""
    return [pair(p) for p in text.split(";") if p.strip()] if text else []


def ends(start: str, destination: str, crs: str | None) -> dict:
    """The body fields of a start, a destination and their CRS."""
    return {"start": pair(start), "destination": pair(destination), "crs": crs}


def options(corner_cutting: bool, neighbours: int, slope_distance: bool) -> dict:
    """The body fields of the route options."""
    return {
        "corner_cutting": corner_cutting,
        "neighbours": neighbours,
        "slope_distance": slope_distance,
    }


def snapping(snap: bool, snap_max_m: float | None) -> dict:
    """The body fields of snapping."""
    return {"snap": snap, "snap_max_m": snap_max_m}


def alternatives(
    alternatives: int, max_stretch: float, max_shared: float, corridor_cells: int
) -> dict:
    """The body fields of the alternatives options."""
    return {
        "alternatives": alternatives,
        "max_stretch": max_stretch,
        "max_shared": max_shared,
        "corridor_cells": corridor_cells,
    }
