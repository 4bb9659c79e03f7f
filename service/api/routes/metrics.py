"""Prometheus metrics: requests by endpoint and status, latency, pool and rasters."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, Counter, Histogram
from prometheus_client.core import GaugeMetricFamily
from prometheus_client.exposition import generate_latest

router = APIRouter(tags=["service"])

_LATENCY_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30)


class Metrics:
    """One registry per app, so several apps in one process (tests) do not collide."""

    def __init__(self, app) -> None:
        self.registry = CollectorRegistry(auto_describe=True)
        self.requests = Counter(
            "costrasterkit_requests",
            "HTTP requests",
            ["method", "endpoint", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "costrasterkit_request_seconds",
            "request latency",
            ["endpoint"],
            buckets=_LATENCY_BUCKETS,
            registry=self.registry,
        )
        self.registry.register(_StateCollector(app))
        self._children: dict[tuple[str, str, int], tuple] = {}

    def observe(self, method: str, endpoint: str, status: int, seconds: float) -> None:
        # ``labels()`` looks the child up under a lock each time; the set of
        # (method, endpoint, status) is small, so keep the children at hand.
        key = (method, endpoint, status)
        children = self._children.get(key)
        if children is None:
            children = (
                self.requests.labels(method, endpoint, str(status)),
                self.latency.labels(endpoint),
            )
            self._children[key] = children
        children[0].inc()
        children[1].observe(seconds)


class _StateCollector:
    """Reads the live state at scrape time: pool occupancy, rasters, caches."""

    def __init__(self, app) -> None:
        self.app = app

    def describe(self):
        return []

    def collect(self):
        pool = getattr(self.app.state, "pool", None)
        if pool is not None:
            yield _gauge(
                "costrasterkit_pool_in_flight", "jobs admitted to the worker pool", pool.in_flight
            )
            yield _gauge(
                "costrasterkit_pool_queue_depth", "jobs waiting for a worker", pool.queue_depth
            )
            yield _gauge(
                "costrasterkit_pool_rejected_total", "jobs refused as overloaded", pool.rejected
            )
            yield _gauge(
                "costrasterkit_pool_timed_out_total", "jobs abandoned on timeout", pool.timed_out
            )
        state = getattr(self.app.state, "service", None)
        if state is not None:
            yield _gauge("costrasterkit_rasters_loaded", "rasters in service", len(state.registry))
            yield _gauge(
                "costrasterkit_rasters_skipped",
                "raster files left out",
                len(state.registry.problems),
            )
            yield from _routing_families(state.registry)


def _routing_families(registry):
    """Per raster: reuse-cache hits, misses, bytes, hit ratio; landmark readiness."""
    names = ("hits", "misses", "bytes", "evictions")
    cache = {
        n: GaugeMetricFamily(
            f"costrasterkit_route_cache_{n}",
            f"route reuse cache {n} (per raster)",
            labels=["raster"],
        )
        for n in names
    }
    ratio = GaugeMetricFamily(
        "costrasterkit_route_cache_hit_ratio",
        "hits / (hits + misses) of the route reuse cache",
        labels=["raster"],
    )
    ready = GaugeMetricFamily(
        "costrasterkit_landmarks_ready",
        "1 when the raster's landmark tables are in use",
        labels=["raster"],
    )
    for raster in registry:
        router = getattr(raster, "router", None)
        if router is None:
            continue
        stats = router.stats()
        counts = stats["route_cache"]
        for n in names:
            cache[n].add_metric([raster.name], float(counts.get(n, 0)))
        asked = counts.get("hits", 0) + counts.get("misses", 0)
        ratio.add_metric([raster.name], counts.get("hits", 0) / asked if asked else 0.0)
        ready.add_metric([raster.name], float(stats["preprocessing"]["state"] == "ready"))
    yield from cache.values()
    yield ratio
    yield ready


def _gauge(name: str, doc: str, value: float) -> GaugeMetricFamily:
    family = GaugeMetricFamily(name, doc)
    family.add_metric([], float(value))
    return family


@router.get(
    "/metrics",
    summary="Prometheus metrics",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}}},
)
def metrics(request: Request) -> Response:
    registry = request.app.state.metrics.registry
    return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)
