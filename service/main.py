"""``create_app(settings)``: the FastAPI application, its lifespan loading the rasters."""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager

from fastapi import FastAPI

from service import __version__, queries
from service.api import batch, errors, health, rasters
from service.api import queries as query_routes
from service.config import Settings
from service.rasters import Registry
from service.routing import Preprocessor

log = logging.getLogger("costrasterkit")

DESCRIPTION = """
Cost rasters in memory; terrain resistance over one simulation time step, least-cost
routes and way points.

**Model.** A cell's resistance is `r = value / max_cost` (NO-GO at `max_cost`, nodata).
A unit moves at `v = max_speed * (1 - r)`. Over one time step the service walks the path
and returns `speed_factor = mean_speed / max_speed` and **`resistance = 1 - speed_factor`**:
the simulator multiplies its unit's speed by `1 - resistance`.

Every error is `{"detail": "...", "code": "..."}`.
"""


def create_app(settings: Settings | None = None, registry: Registry | None = None) -> FastAPI:
    """Build the app; the rasters load in the lifespan (or ``registry`` is used as given)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        loaded = registry or Registry.from_folder(settings.rasters, settings.default_max_cost,
                                                  settings.lazy_min_cells)
        app.state.registry = loaded
        queries.MAX_PATH_CELLS = settings.max_path_cells
        if settings.warm_kernels:
            from service.engine.warm import warm_up

            warm_up()
        options = settings.routing_options()
        for raster in loaded:
            raster.configure_routing(options)
        # Landmark tables are built in the background; queries use plain A* until then.
        app.state.preprocessor = Preprocessor(
            (r.name, r.router) for r in loaded if r.storage == "memory").start()
        app.state.search_pool = ThreadPoolExecutor(settings.search_workers,
                                                   thread_name_prefix="costrasterkit-search")
        log.info("serving rasters: %s", ", ".join(loaded.names()))
        yield
        app.state.preprocessor.stop()
        app.state.search_pool.shutdown(wait=True, cancel_futures=True)

    app = FastAPI(title="costrasterkit", version=__version__, description=DESCRIPTION,
                  lifespan=lifespan)
    app.state.settings = settings
    errors.install(app)
    app.include_router(health.router)
    app.include_router(rasters.router)
    app.include_router(query_routes.router)
    app.include_router(batch.router)
    return app
