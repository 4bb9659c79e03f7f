"""What the running service holds: the current registry, swapped whole on reload."""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field

from service.config import Settings
from service.errors import RasterLoadError, ReloadFailed
from service.rasters import Registry
from service.routing import Preprocessor

log = logging.getLogger("costrasterkit")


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
    started_at: float = field(default_factory=time.time)
    last_reload: ReloadStatus = field(default_factory=ReloadStatus)
    preprocessor: Preprocessor | None = field(default=None, repr=False)
    _reload_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @classmethod
    def load(cls, settings: Settings) -> ServiceState:
        return cls(settings, cls._read(settings))

    @staticmethod
    def _read(settings: Settings) -> Registry:
        return Registry.from_folder(settings.rasters, settings.default_max_cost,
                                    settings.profiles, on_bad=settings.on_bad_raster,
                                    lazy_min_cells=settings.lazy_min_cells)

    def _prepare(self, registry: Registry) -> Preprocessor:
        """Give each raster its router; build landmark tables in the background."""
        options = self.settings.routing_options()
        for raster in registry:
            raster.configure_routing(options)
        return Preprocessor(
            (r.name, r.router) for r in registry if r.storage == "memory").start()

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
                fresh = self._read(self.settings)
            except RasterLoadError as exc:
                self.last_reload = ReloadStatus(time.time(), False, exc.detail)
                log.error("reload failed, still serving %s: %s",
                          ", ".join(self.registry.names()), exc.detail)
                raise ReloadFailed(
                    f"reload failed, still serving the previous rasters: {exc.detail}"
                ) from None
            preprocessor = self._prepare(fresh)
            old, self.preprocessor = self.preprocessor, preprocessor
            self.registry = fresh
            if old is not None:
                old.stop(timeout=0)  # the old tables are dropped with the old rasters
            names = ", ".join(fresh.names())
            self.last_reload = ReloadStatus(time.time(), True, f"serving {names}")
            log.info("reloaded rasters: %s", names)
            return fresh
        finally:
            self._reload_lock.release()
