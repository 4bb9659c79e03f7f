"""The background thread that makes each router's landmark tables in turn."""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterable

from service.engine.router import Router

log = logging.getLogger("costrasterkit")


class Preprocessor:
    """One background thread that builds landmark tables for each router in turn."""

    def __init__(self, routers: Iterable[tuple[str, Router]]) -> None:
        self._routers = list(routers)
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._run, name="costrasterkit-preprocess", daemon=True
        )

    def start(self) -> Preprocessor:
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the thread to stop between tables (a running table is finished first)."""
        self._stop.set()
        self._thread.join(timeout)

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)

    def _run(self) -> None:
        for name, router in self._routers:
            if self._stop.is_set():
                return
            try:
                router.preprocess(self._stop.is_set)
            except Exception:  # a failed table must not take the service down
                log.exception("landmark preprocessing failed for raster %r", name)
                router.preprocessing_state = "failed"
            else:
                if router.preprocessing_state == "ready":
                    log.info(
                        "landmarks ready for raster %r: %s", name, router.stats()["preprocessing"]
                    )
