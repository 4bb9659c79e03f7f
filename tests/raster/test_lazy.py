"""Rasters read window by window answer exactly as the same raster held in memory."""

from __future__ import annotations

import calls as queries
import numpy as np
import pytest
import rasterio
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.errors import NoRoute, RasterLoadError, RequestTooLarge
from service.raster.files import load_raster, open_raster
from service.raster.lazy import LazyCostRaster
from service.raster.registry import LoadOptions, Registry
from tests.conftest import ORIGIN


def write_tiled(path, values, res=(10.0, 10.0), tile=16, overviews=True):
    profile = {
        "driver": "GTiff",
        "width": values.shape[1],
        "height": values.shape[0],
        "count": 1,
        "dtype": values.dtype,
        "crs": "EPSG:3006",
        "tiled": True,
        "blockxsize": tile,
        "blockysize": tile,
        "compress": "deflate",
        "transform": Affine(res[0], 0, ORIGIN[0], 0, -res[1], ORIGIN[1]),
    }
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(values[None])
        if overviews:
            dst.build_overviews([2, 4])
    return path


def terrain(seed, rows=64, cols=80):
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 80, size=(rows, cols)).astype(np.uint8)
    values[rng.random((rows, cols)) < 0.15] = 90
    values[20, 5:70] = 90  # a long wall to go round
    return values


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lazy")
    path = write_tiled(folder / "big.tif", terrain(1))
    lazy = open_raster(path, lazy_min_cells=100)
    lazy.window_max_cells = 10_000
    return lazy, load_raster(path)


def test_large_files_open_lazily(pair):
    lazy, memory = pair
    assert isinstance(lazy, LazyCostRaster) and lazy.storage == "lazy"
    meta = lazy.metadata()
    assert meta["shape"] == memory.metadata()["shape"] and meta["bounds"] == list(memory.bounds)
    assert meta["windowed"]["block_shape"] == [16, 16] and meta["windowed"]["overviews"]
    assert meta["no_go_share"] == pytest.approx(memory.no_go_share, abs=0.08)  # from overviews


def assert_same(a, b):
    """Equal, floats to 1e-9 relative (a window's transform rounds differently)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            assert_same(a[key], b[key])
    elif isinstance(a, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-9)
    else:
        assert a == b


def points(raster, seed, count=2):
    rng = np.random.default_rng(seed)
    free = np.argwhere(~raster.no_go)
    picks = free[rng.integers(len(free), size=count)]
    # Cell centres, or points anywhere in the cells (routes run from the exact points).
    off = rng.uniform(-0.49, 0.49, size=(count, 2)) * (rng.random() < 0.5)
    return [raster.cell_centre(*(cell + d)) for cell, d in zip(picks, off)]


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.floats(1.0, 600.0))
def test_lazy_answers_equal_in_memory_answers(pair, seed, corner_cutting, time_step):
    lazy, memory = pair
    start, dest = points(memory, seed)
    kw = {"corner_cutting": corner_cutting}
    try:
        expected = queries.route(memory, start, dest, **kw)
    except NoRoute:
        with pytest.raises(NoRoute):
            queries.route(lazy, start, dest, **kw)
        return
    assert_same(queries.route(lazy, start, dest, **kw), expected)
    for path in ("least_cost", "straight"):
        a = queries.resistance(
            lazy, start, dest, time_step_s=time_step, max_speed_mps=3.0, path=path, **kw
        )
        b = queries.resistance(
            memory, start, dest, time_step_s=time_step, max_speed_mps=3.0, path=path, **kw
        )
        assert_same(a, b)
    assert_same(queries.line(lazy, start, dest), queries.line(memory, start, dest))
    wa = queries.waypoints(lazy, start, dest, epsilon_m=25.0, **kw)["waypoints"]
    wb = queries.waypoints(memory, start, dest, epsilon_m=25.0, **kw)["waypoints"]
    assert wa == wb


def test_route_round_a_wall_reads_growing_windows(pair):
    lazy, memory = pair
    narrow = LazyCostRaster(lazy.path, "big", lazy.max_cost)
    narrow.first_margin = 2
    start, dest = memory.cell_centre(15, 40), memory.cell_centre(25, 40)
    got = queries.route(narrow, start, dest)
    assert got["cost_m"] == pytest.approx(queries.route(memory, start, dest)["cost_m"])
    windowed = narrow.metadata()["windowed"]
    assert windowed["searches"] == 1
    assert windowed["windows_read"] >= 4  # the endpoints' box, then windows that grow
    assert windowed["cells_read"] < 3 * memory.values.size


def test_lazy_window_limit_has_a_code(pair):
    lazy, memory = pair
    small = LazyCostRaster(lazy.path, "big", lazy.max_cost, window_max_cells=300)
    start, dest = memory.cell_centre(15, 40), memory.cell_centre(25, 40)
    with pytest.raises(RequestTooLarge, match="COSTRASTERKIT_WINDOW_MAX_CELLS"):
        queries.route(small, start, dest)
    with pytest.raises(RequestTooLarge, match="window by window"):
        queries.line(small, memory.cell_centre(0, 0), memory.cell_centre(63, 79))


def test_lazy_rasters_must_be_small_unsigned_integers(tmp_path):
    path = write_tiled(tmp_path / "wide.tif", np.zeros((20, 20), dtype=np.int32), overviews=False)
    assert open_raster(path, lazy_min_cells=10**6).storage == "memory"
    with pytest.raises(RasterLoadError, match="uint8 or uint16"):
        open_raster(path, lazy_min_cells=100)
    write_tiled(tmp_path / "ok.tif", np.zeros((20, 20), dtype=np.uint16))
    (tmp_path / "wide.tif").unlink()
    kinds = {
        r.name: r.storage for r in Registry.from_folder(tmp_path, LoadOptions(lazy_min_cells=300))
    }
    assert kinds == {"ok": "lazy"}
