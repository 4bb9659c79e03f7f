"""``create_app(settings)``: the FastAPI application, its lifespan loading the rasters."""

from __future__ import annotations

import asyncio
import inspect
import logging
import signal
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager

from fastapi import FastAPI
from starlette.middleware.cors import CORSMiddleware

from service import __version__
from service.api import docs, errors, openapi
from service.api.fastlane import ResistanceFastLane, standing_in_for
from service.api.middleware import BearerAuth, BodyLimit, RequestContext
from service.api.pool import WorkerPool
from service.api.routes import (
    admin,
    batch,
    health,
    line,
    metrics,
    page,
    pathcheck,
    pictures,
    rasters,
    reach,
    relief,
    resistance,
    route,
    scenarios,
    sight,
)
from service.api.state import ServiceState
from service.config import Settings
from service.errors import ReloadFailed
from service.raster.registry import Registry

log = logging.getLogger("costrasterkit")

DESCRIPTION = """
Cost rasters in memory; terrain resistance over one simulation time step, least-cost
routes and way points.

**Model.** A cell's resistance is `r = value / max_cost` (NO-GO at `max_cost`, nodata).
A unit moves at `v = max_speed * (1 - r)`. Over one time step the service walks the path
and returns `speed_factor = mean_speed / max_speed` and **`resistance = 1 - speed_factor`**:
the simulator multiplies its unit's speed by `1 - resistance`.

**Positions are points.** A start or destination is the exact point given (the cell
holding it, floor rule, is echoed as `start_cell` / `destination_cell`). It joins the
graph of cell centres by straight segments to its own cell's centre and the centres of
that cell's 8 neighbours (start and destination directly, when their cells are the same
or neighbours). A point on a centre-to-centre segment (within 1e-8 cell, strictly
between its ends, both ends passable) joins the graph at that segment's ends only: every
`position` returned past a route's first piece lies on one, so a re-plan from it goes on
along the same route at the same remaining cost. A straight segment costs, in every cell
it crosses, the length inside that cell times the cell's slowness `1 / (1 - r)` (between
two neighbouring centres: half in each); it is blocked by a NO-GO cell, or without
`corner_cutting` by a grid corner passed diagonally between two NO-GO cells. A route is
the polyline *start, cell centres, destination*; `cost_m`, `length_m` and
`travel_time_s` include the partial first and last pieces. The time step walks that
polyline piece by piece; `position` is the exact point reached and `distance_m` the
polyline's length up to it, so feeding `position` back is additive. A unit stopped by
NO-GO stands 1 mm short of the edge, inside its last passable cell. Cost distance,
isochrones, path checks and every alternative route run from the exact points too (an
alternative is the cheapest path from point to point inside a corridor around a
penalised search's path). With 16 neighbours a point joins its cell's 16 neighbours too.
(`crs: pixel` points name cell centres.)

**Slope-true distance** (`slope_distance: true`) keeps these joins and measures lengths
in 3-D over the ground. A centre-to-centre move is `sqrt(s^2 + dz^2)` long (times the
mean slowness of the cells it crosses; an unknown height counts as level). Wherever a
piece runs along a move's segment (within 1e-8 cell of it, in its direction within 1e-6:
a join from a point on it, such as a returned `position`) the ground is that move's
straight line: the piece costs its fraction of the
move. Every other piece (a join from any other point, the direct start-destination join,
a straight path) runs over the bilinear surface through the centres' heights (clamped at
the border; a square with an unknown corner is level) and costs the integral of slowness
times its 3-D arc length, in closed form. Example, 1 m cells, heights 0, 0 / 0, 4 at the
centres (0,0), (0,1) / (1,0), (1,1): the move (0,0) -> (1,1) is `sqrt(1+1+16) = 4.243`
long, the piece from the corner (0.5,0.5) to (1,1) half of it, 2.121; the piece
(0.5,0) -> (0.5,1) climbs `z = 2 v`: `sqrt(1 + 4) = 2.236`. Every piece's ground is fixed
by the line it lies on, so costs stay additive at any point: the walk covers 3-D length
at each cell's speed, `distance_m` is the 3-D length walked over the ground, `length_m`
the route's 3-D length, and feeding `position` back continues the same route.

Every error is `{"detail": "...", "code": "..."}`.
"""


def create_app(
    settings: Settings | None = None,
    registry: Registry | None = None,
    reloader: Callable[[], dict] | None = None,
) -> FastAPI:
    """Build the app; the rasters load in the lifespan (or ``registry`` is used as given).

    ``reloader`` (in a worker of ``serve --workers``) replaces the process's own reload:
    it asks the supervisor to reload every worker and returns what they serve.
    """
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if registry is not None:
            state = ServiceState(settings, registry, settings.limits())
        else:
            state = await asyncio.to_thread(ServiceState.load, settings)
        state.reloader = reloader
        app.state.service = state
        app.state.pool = WorkerPool(
            settings.request_threads, settings.queue_limit, settings.request_timeout_s
        )
        # Liveness at once; readiness (/readyz) once the kernels are compiled.
        state.warm_up(settings.warm_kernels)
        state.start_routing()  # landmark tables build in the background; plain A* until then
        # Searches inside one batch run side by side here (compiled, the GIL released).
        app.state.search_pool = ThreadPoolExecutor(
            settings.search_threads, thread_name_prefix="costrasterkit-search"
        )
        _reload_on_sighup(state)
        log.info("serving rasters: %s", ", ".join(state.registry.names()))
        try:
            yield
        finally:
            app.state.pool.shutdown()
            app.state.search_pool.shutdown(wait=True, cancel_futures=True)
            state.stop_routing()

    app = FastAPI(
        title="costrasterkit",
        version=__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        **_telemetry(settings.opentelemetry),
    )
    app.state.settings = settings
    _install_middleware(app, settings)
    for module in (
        health,
        admin,
        rasters,
        resistance,
        batch,
        route,
        line,
        pictures,
        relief,
        metrics,
        pathcheck,
        reach,
        sight,
        scenarios,
    ):
        app.include_router(module.router)
    page.install(app)
    docs.install(app)  # /docs and /redoc with no CDN
    openapi.install(app, token_required=settings.token is not None)
    return app


def _telemetry(enabled: bool) -> dict:
    """FastAPI's native OpenTelemetry switched as the settings say.

    FastAPI 0.16x and later instrument every request when an OpenTelemetry SDK has set up
    providers, and look for them on every request (about 10 us of a ~200 us time step) even
    when none has. Off by default: the service has its own access log and ``/metrics``.
    Older FastAPI has no such instrumentation and no ``telemetry`` argument.
    """
    if "telemetry" not in inspect.signature(FastAPI).parameters:
        return {}
    return {"telemetry": {"tracing": enabled, "metrics": enabled, "logs": enabled}}


def _install_middleware(app: FastAPI, settings: Settings) -> None:
    """Innermost first: the fast lane, error catching, body limit, token, CORS, request
    context (so the fast lane's answers are logged, counted and guarded as any other)."""
    if settings.fast_lane:
        app.add_middleware(ResistanceFastLane, route=standing_in_for(resistance.router))
    errors.install(app)
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    if settings.token is not None:
        app.add_middleware(BearerAuth, token=settings.token.get_secret_value())
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "PUT", "DELETE"],
            allow_headers=["*"],
        )
    app.state.metrics = metrics.Metrics(app)
    app.add_middleware(RequestContext, metrics=app.state.metrics, log_requests=settings.access_log)


def _reload_on_sighup(state: ServiceState) -> None:
    """``kill -HUP`` reloads the rasters (only where the loop runs in the main thread)."""
    loop = asyncio.get_running_loop()

    def reload_quietly() -> None:
        try:
            (state.reloader or state.reload)()
        except ReloadFailed as exc:
            log.error("SIGHUP reload: %s", exc.detail)

    try:
        loop.add_signal_handler(signal.SIGHUP, lambda: loop.run_in_executor(None, reload_quietly))
    except (ValueError, RuntimeError, NotImplementedError, AttributeError):
        log.debug("SIGHUP reload not available in this thread or platform")
