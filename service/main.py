"""``create_app(settings)``: the FastAPI application, its lifespan loading the rasters."""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

from fastapi import FastAPI

from service import __version__, queries
from service.api import errors, health, rasters
from service.api import queries as query_routes
from service.config import Settings
from service.rasters import Registry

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
        app.state.registry = registry or Registry.from_folder(
            settings.rasters, settings.default_max_cost, settings.profiles
        )
        queries.MAX_PATH_CELLS = settings.max_path_cells
        if settings.warm_kernels:
            from service.engine.route import warm_up

            warm_up()
        log.info("serving rasters: %s", ", ".join(app.state.registry.names()))
        yield

    app = FastAPI(title="costrasterkit", version=__version__, description=DESCRIPTION,
                  lifespan=lifespan)
    app.state.settings = settings
    errors.install(app)
    app.include_router(health.router)
    app.include_router(rasters.router)
    app.include_router(query_routes.router)
    return app
