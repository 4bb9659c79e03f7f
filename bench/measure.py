"""Measuring helpers: medians of repeated runs, peak resident memory of one call."""

from __future__ import annotations

import statistics
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass
class Timed:
    value: Any
    seconds: list[float]

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)


def timed(fn: Callable[[], Any], runs: int = 3) -> Timed:
    """Call ``fn`` ``runs`` times; keep the last value and every wall-clock time."""
    seconds = []
    value = None
    for _ in range(max(runs, 1)):
        began = time.perf_counter()
        value = fn()
        seconds.append(time.perf_counter() - began)
    return Timed(value, seconds)


def _status(key: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) * 1024
    raise KeyError(key)


def peak_memory(fn: Callable[[], Any]) -> tuple[Any, int, int]:
    """``(value, peak RSS growth, tracemalloc peak)`` in bytes for one call of ``fn``.

    The resident peak is reset first (Linux ``/proc/self/clear_refs``), so it counts
    everything the call touched, numba-allocated arrays included; tracemalloc sees
    only Python-side allocations. Without ``/proc`` the RSS figure is -1.
    """
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        base = _status("VmRSS")
    except OSError:
        base = None
    tracemalloc.start()
    try:
        value = fn()
        _, traced = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    rss = _status("VmHWM") - base if base is not None else -1
    return value, rss, traced


def mib(n: float) -> str:
    return "n/a" if n < 0 else f"{n / 2**20:,.1f} MiB"


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:,.2f} ms" if seconds < 10 else f"{seconds:,.1f} s"
