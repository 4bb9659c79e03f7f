"""A bounded pool for CPU-bound work, so the event loop stays free for /healthz.

Admission is counted from submission until the work really ends (not until the waiting
request gives up), so clients that disconnect cannot pile up hidden work.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

from service.errors import Overloaded, RequestTimeout


class WorkerPool:
    """``threads`` threads plus room for ``queue_limit`` waiting jobs; beyond: Overloaded.

    (The threads of one process, ``COSTRASTERKIT_REQUEST_THREADS``; not the worker
    processes of ``serve --workers``.)
    """

    def __init__(self, threads: int, queue_limit: int, timeout_s: float | None = None) -> None:
        self.threads = threads
        self.capacity = threads + queue_limit
        self.timeout_s = timeout_s
        self._executor = ThreadPoolExecutor(threads, thread_name_prefix="costrasterkit-work")
        self._lock = threading.Lock()
        self._admitted = 0
        self.rejected = 0
        self.timed_out = 0

    @property
    def in_flight(self) -> int:
        return self._admitted

    @property
    def queue_depth(self) -> int:
        """Jobs admitted but not yet running on a thread."""
        return max(0, self._admitted - self.threads)

    def _admit(self) -> None:
        with self._lock:
            if self._admitted >= self.capacity:
                self.rejected += 1
                raise Overloaded(
                    f"all {self.threads} request threads are busy and "
                    f"{self.capacity - self.threads} "
                    "requests are already waiting; retry shortly",
                    retry_after_s=1,
                )
            self._admitted += 1

    def _release(self, _: Future) -> None:
        with self._lock:
            self._admitted -= 1

    async def run(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """Run ``fn(*args, **kwargs)`` on a worker and wait for it.

        Raises
        ------
        Overloaded
            At once, when the pool and its queue are full.
        RequestTimeout
            When the work takes longer than ``timeout_s`` (the caller stops waiting;
            the work itself is bounded by the engine's own limits).
        """
        self._admit()
        try:
            future = self._executor.submit(fn, *args, **kwargs)
        except RuntimeError:  # shutting down
            self._release(None)  # type: ignore[arg-type]
            raise Overloaded("the service is shutting down", retry_after_s=5) from None
        future.add_done_callback(self._release)
        waiting = asyncio.wrap_future(future)
        try:
            return await asyncio.wait_for(asyncio.shield(waiting), self.timeout_s)
        except asyncio.TimeoutError:
            future.cancel()  # drops it if it has not started
            self.timed_out += 1
            raise RequestTimeout(
                f"the request took longer than {self.timeout_s:g} s and was abandoned; "
                "ask for a shorter route or raise COSTRASTERKIT_REQUEST_TIMEOUT_S"
            ) from None
        except asyncio.CancelledError:
            future.cancel()
            raise

    def shutdown(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)
