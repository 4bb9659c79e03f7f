"""GeoJSON (RFC 7946, lon/lat) of the lines operations return."""

from __future__ import annotations

import numpy as np

from service.raster.coords import map_to_lonlat


def line_feature(view, xy: np.ndarray, properties: dict) -> dict:
    """A LineString Feature through the map points ``xy`` (a single point is doubled)."""
    lonlat = map_to_lonlat(view, xy)
    coords = lonlat.tolist() if len(lonlat) > 1 else lonlat.tolist() * 2
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": properties,
    }
