"""What the running service holds: the current registry, swapped whole on reload."""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field

from service.config import Settings
from service.engine.router import Preprocessor
from service.errors import RasterLoadError, ReloadFailed
from service.ops.options import Limits
from service.raster.memory import CostRaster
from service.raster.registry import Registry

log = logging.getLogger("costrasterkit")


def read_rasters(settings: Settings) -> Registry:
    """The registry of the settings' raster folder or ``s3://`` location (raises
    ``RasterLoadError``)."""
    return Registry.from_location(settings.rasters, settings.load_options())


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
    _reload_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @classmethod
    def load(cls, settings: Settings) -> ServiceState:
        return cls(settings, read_rasters(settings), settings.limits())

    def _prepare(self, registry: Registry) -> Preprocessor:
        """Build each in-memory raster's landmark tables in the background."""
        return Preprocessor(
            (r.name, r.router) for r in registry if isinstance(r, CostRaster)
        ).start()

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
