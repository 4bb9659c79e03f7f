"""A scenario costs memory for what it changes: measured in /proc/self/smaps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from affine import Affine
from rasterio.crs import CRS

from service.raster.book import obstacle_of
from service.raster.memory import CostRaster
from service.raster.scenario import derive

SMAPS = Path("/proc/self/smaps")


def private_kib(array: np.ndarray) -> int:
    """KiB copied on write in the mapping that holds ``array`` (smaps ``Anonymous``: the
    file's own page-cache pages, shared and reclaimable, do not count)."""
    address = array.ctypes.data
    inside = False
    for line in SMAPS.read_text().splitlines():
        head = line.split()[0]
        if "-" in head and ":" not in head:
            start, end = (int(part, 16) for part in head.split("-"))
            inside = start <= address < end
        elif inside and head == "Anonymous:":
            return int(line.split()[1])
    raise AssertionError("mapping not found")


@pytest.mark.skipif(not SMAPS.exists(), reason="needs Linux /proc")
def test_a_small_scenario_copies_only_the_pages_it_touches():
    values = np.full((2000, 2000), 20, dtype=np.uint8)  # 4 MB of values
    base = CostRaster("big", values, Affine(10, 0, 0, 0, -10, 0), CRS.from_epsg(3006), 90)
    ring = [[5000, -5000], [5100, -5000], [5100, -5100], [5000, -5100], [5000, -5000]]
    specs = [
        {"id": "a", "geometry": {"type": "Polygon", "coordinates": [ring]}, "effect": {"add": 9}},
        {"id": "b", "geometry": {"type": "Polygon", "coordinates": [ring]}, "effect": "no_go"},
    ]
    derived = derive(base, [obstacle_of(s) for s in specs], 10**6)
    raster = derived.raster
    values_kib, no_go_kib = private_kib(raster.values), private_kib(raster.no_go)
    # 12 rows of 12 cells: at most 12 pages of values and 12 of the mask are copied.
    assert 0 < values_kib <= 12 * 4 and 0 < no_go_kib <= 12 * 4
    assert derived.private_pages * 4 >= values_kib + no_go_kib
    assert raster.values[500, 500] == 90 and base.values[500, 500] == 20
    # NO-GO appeared: labels of its own (made on the first query), counted in bytes.
    raster.components(False)
    assert derived.nbytes == derived.private_pages * 4096 + raster.components_made()[0].nbytes
    # Only raised, no NO-GO change: the base's labels serve, nothing but pages is held.
    slower = derive(base, [obstacle_of(specs[0])], 10**6)
    slower.raster.components(False)
    assert slower.shares_labels and slower.nbytes == slower.private_pages * 4096 <= 24 * 4096
