"""Shaded relief: Horn's hillshade against the textbook formula, and relief.png."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from PIL import Image

from service.render.relief import hillshade


def reference_hillshade(z, dy, dx, azimuth_deg=315.0, altitude_deg=45.0):
    """Cell by cell, as the textbook (ESRI's "How Hillshade works") writes it."""
    rows, cols = len(z), len(z[0])

    def at(r, c):  # edges repeated outward
        return z[min(max(r, 0), rows - 1)][min(max(c, 0), cols - 1)]

    zenith = math.radians(90 - altitude_deg)
    azimuth = math.radians((360 - azimuth_deg + 90) % 360)
    out = []
    for r in range(rows):
        line = []
        for c in range(cols):
            a, b, cc = at(r - 1, c - 1), at(r - 1, c), at(r - 1, c + 1)
            d, f = at(r, c - 1), at(r, c + 1)
            g, h, i = at(r + 1, c - 1), at(r + 1, c), at(r + 1, c + 1)
            dzdx = ((cc + 2 * f + i) - (a + 2 * d + g)) / (8 * dx)
            dzdy = ((g + 2 * h + i) - (a + 2 * b + cc)) / (8 * dy)
            slope = math.atan(math.sqrt(dzdx**2 + dzdy**2))
            if dzdx != 0:
                aspect = math.atan2(dzdy, -dzdx)
                if aspect < 0:
                    aspect += 2 * math.pi
            else:
                aspect = math.pi / 2 if dzdy > 0 else (3 * math.pi / 2 if dzdy < 0 else 0)
            value = math.cos(zenith) * math.cos(slope) + math.sin(zenith) * math.sin(
                slope
            ) * math.cos(azimuth - aspect)
            line.append(max(0.0, value))
        out.append(line)
    return np.array(out)


@pytest.mark.parametrize("spacing", [(10.0, 10.0), (20.0, 10.0), (30.0, 50.0)])
@pytest.mark.parametrize("azimuth, altitude", [(315, 45), (135, 30), (90, 60)])
def test_hillshade_is_the_textbook_formula(spacing, azimuth, altitude):
    z = np.random.default_rng(7).uniform(0, 40, size=(6, 7))
    got = hillshade(z, spacing, azimuth_deg=azimuth, altitude_deg=altitude)
    want = reference_hillshade(z.tolist(), *spacing, azimuth_deg=azimuth, altitude_deg=altitude)
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_hillshade_lights_slopes_facing_the_sun():
    cols = np.arange(5, dtype=float)
    rises_east = np.tile(cols * 10, (5, 1))  # faces west: towards a north-west sun
    flat = np.zeros((5, 5))
    assert (hillshade(-rises_east, (10, 10)) < hillshade(flat, (10, 10))).all()  # faces east
    assert (hillshade(rises_east, (10, 10)) > hillshade(flat, (10, 10))).all()
    assert hillshade(flat, (10, 10))[2, 2] == pytest.approx(math.sqrt(0.5))


def test_hillshade_of_an_unknown_height_is_unknown():
    z = np.zeros((5, 5))
    z[2, 2] = np.nan
    shade = hillshade(z, (10, 10))
    assert np.isnan(shade[1:4, 1:4]).all() and np.isfinite(shade[0]).all()


# -- over HTTP ---------------------------------------------------------------------------


def test_relief_png_lies_where_the_preview_lies(api):
    query = {"bbox": "600000,6699900,600120,6700000", "width": 240}
    relief = api.get("/rasters/corridor/relief.png", params=query)
    preview = api.get("/rasters/corridor/preview.png", params={**query, "legend": "false"})
    assert relief.status_code == 200 and relief.headers["content-type"] == "image/png"
    assert relief.headers["x-bbox"] == preview.headers["x-bbox"]
    assert relief.headers["x-crs"] == "EPSG:3006"
    image = Image.open(io.BytesIO(relief.content))
    assert image.mode == "LA" and image.size == Image.open(io.BytesIO(preview.content)).size
    grey, alpha = (np.asarray(band) for band in image.split())
    assert (alpha == 255).all()
    # the corridor is flat but for a 6 m ridge along row 3 west of column 8: its north
    # side (rows 2) faces the sun, its south side (row 4) turns away from it
    flat = round(255 * math.sqrt(0.5))
    px_per_cell = 240 // 12
    row = lambda r: grey[r * px_per_cell + px_per_cell // 2, : 6 * px_per_cell]  # noqa: E731
    assert (row(2) > flat).all() and (row(4) < flat).all()
    assert np.abs(row(8).astype(int) - flat).max() <= 1


def test_relief_png_of_a_raster_without_elevation(api):
    r = api.get("/rasters/walled/relief.png")
    assert r.status_code == 422
    assert r.json()["code"] == "no_elevation" and "'walled' has none" in r.json()["detail"]
    assert api.get("/rasters/nope/relief.png").json()["code"] == "raster_not_found"
    assert api.get("/rasters/corridor/relief.png", params={"nope": 1}).status_code == 422
