"""What the running service holds: the current registry, swapped whole on reload."""

from __future__ import annotations

import gc
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from service.config import Settings
from service.engine.preprocessor import Preprocessor
from service.errors import RasterLoadError, ReloadFailed
from service.ops.options import Limits
from service.raster.book import ScenarioBook
from service.raster.memory import CostRaster
from service.raster.registry import Registry

log = logging.getLogger("costrasterkit")


def read_rasters(settings: Settings) -> Registry:
    """The registry of the settings' raster folder or ``s3://`` location (raises
    ``RasterLoadError``)."""
    return Registry.from_location(settings.rasters, settings.load_options())


def share(registry: Registry) -> None:
    """Compute the derived arrays every route reads (grids, region labels) now, not on a
    raster's first request; before a fork, so that the workers share them."""
    for raster in registry:
        if isinstance(raster, CostRaster):
            raster.grid.min_slowness  # noqa: B018 - cached on first use
            raster.components(False)
            raster.components(True)


def settle_heap() -> None:
    """Move every object alive now (modules, compiled kernels, the app, the rasters'
    bookkeeping: some 200 000 of them) out of the garbage collector's sight.

    A full collection walks them all, about 90 ms here, and the allocations of a busy
    service (a 1000-unit batch makes some 50 000 objects) trigger one every few
    seconds: a 90 ms stall of every request in flight. Frozen, they are never walked;
    what requests allocate is collected as before. After a reload, the frozen objects
    are thawed first, so that the old rasters (held in reference cycles) are freed.
    """
    gc.unfreeze()
    gc.collect()
    gc.freeze()


@dataclass
class ReloadStatus:
    at: float | None = None
    ok: bool | None = None
    detail: str = ""


@dataclass
class ServiceState:
    """The registry in service, plus the outcome of the last reload.

    A request takes :attr:`registry` once and keeps that object: a reload builds a
    complete new :class:`Registry` beside the old one and swaps the reference, so no
    request ever sees a half-loaded set of rasters.
    """

    settings: Settings
    registry: Registry
    limits: Limits = field(default_factory=Limits)
    started_at: float = field(default_factory=time.time)
    last_reload: ReloadStatus = field(default_factory=ReloadStatus)
    preprocessor: Preprocessor | None = field(default=None, repr=False)
    scenarios: ScenarioBook | None = field(default=None, repr=False)
    #: Set once the numba kernels are compiled (or loaded): until then /readyz says 503.
    warm: threading.Event = field(default_factory=threading.Event, repr=False)
    #: In a worker process: asks the supervisor to reload every worker (see prefork).
    reloader: Callable[[], dict] | None = field(default=None, repr=False)
    _reload_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @classmethod
    def load(cls, settings: Settings) -> ServiceState:
        return cls(settings, read_rasters(settings), settings.limits())

    def __post_init__(self) -> None:
        if self.scenarios is None:  # every stored scenario applied to the rasters loaded
            self.scenarios = self.settings.scenario_book()
            self.scenarios.bind(self.registry)

    def _prepare(self, registry: Registry) -> Preprocessor:
        """Build each in-memory raster's landmark tables in the background."""
        return Preprocessor(
            (r.name, r.router) for r in registry if isinstance(r, CostRaster)
        ).start()

    def warm_up(self, enabled: bool) -> None:
        """Compile the kernels and label the regions in the background (the port answers
        /healthz meanwhile; /readyz once this is done)."""
        if not enabled:
            self.warm.set()
            return

        def run() -> None:
            from service.engine.warm import warm_up

            began = time.perf_counter()
            try:
                warm_up()
                share(self.registry)
            except Exception:  # a failed warm-up leaves the work to the first requests
                log.exception("warm-up failed")
            settle_heap()
            log.info("kernels and region labels ready in %.1f s", time.perf_counter() - began)
            self.warm.set()

        threading.Thread(target=run, name="costrasterkit-warm-up", daemon=True).start()

    def start_routing(self) -> None:
        self.preprocessor = self._prepare(self.registry)

    def stop_routing(self) -> None:
        if self.preprocessor is not None:
            self.preprocessor.stop()

    def reload(self) -> Registry:
        """Read the folder again and swap it in; on failure keep serving the old set.

        Raises
        ------
        ReloadFailed
            If another reload is running, or the folder cannot be loaded (the old
            rasters keep serving; the reason is kept in :attr:`last_reload`).
        """
        if not self._reload_lock.acquire(blocking=False):
            raise ReloadFailed("a reload is already running; try again when it has finished")
        try:
            try:
                fresh = read_rasters(self.settings)
            except RasterLoadError as exc:
                self.last_reload = ReloadStatus(time.time(), False, exc.detail)
                log.error(
                    "reload failed, still serving %s: %s",
                    ", ".join(self.registry.names()),
                    exc.detail,
                )
                raise ReloadFailed(
                    f"reload failed, still serving the previous rasters: {exc.detail}"
                ) from None
            share(fresh)
            if self.scenarios is not None:
                self.scenarios.bind(fresh)  # every scenario applied again (or marked stale)
            _hand_on_tables(self.registry, fresh)
            preprocessor = self._prepare(fresh)
            old, self.preprocessor = self.preprocessor, preprocessor
            self.registry = fresh
            if old is not None:
                old.stop(timeout=0)  # the old tables are dropped with the old rasters
            if self.warm.is_set():
                settle_heap()  # the old rasters freed, the new ones frozen
            names = ", ".join(fresh.names())
            self.last_reload = ReloadStatus(time.time(), True, f"serving {names}")
            log.info("reloaded rasters: %s", names)
            return fresh
        finally:
            self._reload_lock.release()


def _hand_on_tables(old: Registry, fresh: Registry) -> None:
    """A reloaded raster of the same name and shape gets the tables of the one it
    replaces to customise (only where costs fell: :mod:`~service.engine.landmark_repair`)
    instead of building its own; an unchanged file's tables are read from the cache."""
    for raster in fresh:
        if not isinstance(raster, CostRaster) or raster.name not in old.names():
            continue
        before = old.get(raster.name)
        if not isinstance(before, CostRaster) or before.shape != raster.shape:
            continue
        tables = before.router.landmarks if "router" in before.__dict__ else None
        if tables is not None and before.sampling == raster.sampling:
            raster.router.predecessor = (before.grid, tables)
