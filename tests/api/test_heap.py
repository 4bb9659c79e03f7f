"""The service's start-up objects are frozen out of the garbage collector's walks (a
full collection of them took ~90 ms), and a reload still frees the rasters it replaces."""

from __future__ import annotations

import gc
import weakref

from service.api.state import ServiceState
from service.config import Settings
from tests.conftest import corridor, write_raster


def test_warm_up_freezes_the_heap_and_a_reload_frees_the_old_rasters(tmp_path):
    folder = tmp_path / "rasters"
    folder.mkdir()
    write_raster(folder / "corridor.tif", corridor())
    state = ServiceState.load(Settings(rasters=folder))
    try:
        gc.unfreeze()
        state.warm_up(True)
        assert state.warm.wait(300)
        assert gc.get_freeze_count() > 1000
        old = weakref.ref(state.registry.get("corridor"))
        old().router.path((1, 1), (5, 10), False)  # a router and its caches, in cycles
        state.reload()
        assert old() is None  # thawed, collected, and the new set frozen instead
        assert state.registry.get("corridor") is not None and gc.get_freeze_count() > 1000
    finally:
        state.stop_routing()
        gc.unfreeze()
