"""Settings: raster folder, host/port and limits, from the CLI or ``COSTRASTERKIT_*`` env."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import Field, PrivateAttr, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from service import default_cache_dir
from service.engine.router import RouterConfig
from service.ops.options import Limits
from service.raster.book import ScenarioBook, ScenarioLimits
from service.raster.registry import LoadOptions
from service.raster.store import open_store

MIB = 1 << 20

#: Where scenarios persist by default: the XDG state folder (not beside the rasters,
#: which may be a read-only mount shared by several hosts).
DEFAULT_STATE_DIR = Path("~/.local/state/costrasterkit")

#: The repository's ``rasters/`` folder (holds the embedded default raster).
REPO_RASTERS = Path(__file__).resolve().parents[1] / "rasters"


class Settings(BaseSettings):
    """Everything the process can be told; env names are ``COSTRASTERKIT_<FIELD>``."""

    model_config = SettingsConfigDict(env_prefix="COSTRASTERKIT_", extra="ignore")

    rasters: Path = Field(
        REPO_RASTERS,
        description="folder whose *.tif files are loaded, or s3://bucket/prefix "
        "(service/raster/objectstore.py)",
    )
    profiles: Path | None = Field(
        None,
        description="unit-class profiles for the folder's *.layers stacks "
        "(default: <rasters>/profiles)",
    )
    host: str = Field("127.0.0.1", description="bind address (loopback by default)")
    port: int = Field(8000, ge=0, le=65535)
    default_max_cost: int = Field(90, ge=1, le=65535, description="when a file has no tag")
    max_path_cells: int = Field(
        5_000_000, ge=1, description="longest path (in cells) a response may list"
    )
    warm_kernels: bool = Field(True, description="compile numba kernels at start-up")
    search_threads: int = Field(
        2,
        ge=1,
        le=64,
        description="route searches run at once per raster (one workspace each), and "
        "threads running the searches of one batch (was COSTRASTERKIT_SEARCH_WORKERS)",
    )
    route_cache_bytes: int = Field(
        256 * MIB,
        ge=0,
        description="byte budget of the search trees kept per raster for "
        "successive time steps toward the same destination (0 = no reuse cache)",
    )
    route_band_cells: float = Field(
        2.0,
        ge=0,
        le=1000,
        description="a route search goes on past its start by this many cells' cost, so "
        "that a unit a little off its route next step is still read off the saved tree "
        "(0 = stop at the start)",
    )
    landmarks: int = Field(
        16, ge=0, le=64, description="landmarks for ALT route search (0 = no preprocessing)"
    )
    landmark_max_bytes: int = Field(
        1024 * MIB,
        ge=0,
        description="largest landmark tables per raster (4 bytes a cell "
        "and landmark); fewer landmarks are used if the configured number does not fit",
    )
    landmark_min_cells: int = Field(
        1_000_000, ge=0, description="rasters smaller than this get no landmark tables"
    )
    lazy_min_cells: int = Field(
        1 << 28,
        ge=1,
        description="rasters with at least this many cells are not loaded but "
        "read window by window (tiled GeoTIFF / COG, uint8 or uint16)",
    )
    window_max_cells: int = Field(
        36_000_000,
        ge=1,
        description="largest window a route search on a lazily read raster "
        "may read to prove its path optimal (about 14 bytes a cell while it searches)",
    )
    landmark_min_region: int = Field(
        1000, ge=1, description="connected regions smaller than this get no landmarks"
    )
    landmark_threads: int = Field(
        2,
        ge=1,
        le=64,
        description="landmark tables built at once (each needs 29 bytes a cell while it runs)",
    )
    cost_distance_max_cells: int = Field(
        16_000_000,
        ge=1,
        description="most cells a cost-distance or isochrone window may "
        "hold (about 15 bytes a cell while it runs, plus the GeoTIFF); beyond: 413 "
        "cost_distance_too_large",
    )
    max_search_cells: int = Field(
        20_000_000,
        ge=0,
        description="cells one route search may expand before it is "
        "stopped with 422 search_too_large (0: no limit); bounds the work of any request",
    )
    max_batch: int = Field(2000, ge=1, description="most queries one batch request may hold")
    state_dir: Path = Field(
        DEFAULT_STATE_DIR,
        description="folder of the SQLite database the scenarios persist in "
        "(made on the first PUT)",
    )
    state_url: str | None = Field(
        None,
        description="postgresql://... to keep the scenarios in PostgreSQL (several hosts) "
        "instead of SQLite under state_dir",
    )
    max_obstacles: int = Field(100, ge=1, description="most obstacles one scenario may hold")
    max_scenarios: int = Field(50, ge=1, description="most scenarios one raster may hold")
    max_obstacle_cells: int = Field(
        1_000_000, ge=1, description="most cells one obstacle may touch"
    )
    scenario_tables_bytes: int = Field(
        256 * 2**20,
        ge=0,
        description="largest landmark tables a scenario that lowers costs gets a customised "
        "copy of (0: none; larger rasters' such scenarios search with the octile bound)",
    )

    def scenario_book(self) -> ScenarioBook:
        """The scenarios' store (bound to the rasters by the service state)."""
        return ScenarioBook(
            open_store(self.state_dir, self.state_url),
            ScenarioLimits(
                self.max_obstacles,
                self.max_scenarios,
                self.max_obstacle_cells,
                self.scenario_tables_bytes,
            ),
        )

    def load_options(self) -> LoadOptions:
        """How the raster folder is read and each raster's router made (plain values:
        the layers below know nothing of pydantic)."""
        routing = RouterConfig(
            workspaces=self.search_threads,
            cache_bytes=self.route_cache_bytes,
            band_cells=self.route_band_cells,
            landmarks=self.landmarks,
            landmark_max_bytes=self.landmark_max_bytes,
            landmark_min_cells=self.landmark_min_cells,
            landmark_min_region=self.landmark_min_region,
            landmark_threads=self.landmark_threads,
            cache_dir=str(self.cache_dir / "tables"),
        )
        return LoadOptions(
            default_max_cost=self.default_max_cost,
            profiles=self.profiles,
            on_bad=self.on_bad_raster,
            lazy_min_cells=self.lazy_min_cells,
            window_max_cells=self.window_max_cells,
            routing=routing,
        )

    def limits(self) -> Limits:
        """What one request may cost, for every operation."""
        return Limits(
            max_path_cells=self.max_path_cells,
            max_search_cells=self.max_search_cells,
            cost_distance_max_cells=self.cost_distance_max_cells,
            max_batch=self.max_batch,
        )

    # -- access ---------------------------------------------------------------------
    token: SecretStr | None = Field(
        None,
        description="bearer token; when set, every endpoint but /healthz needs it, "
        "and admin endpoints always do",
    )
    cors_origins: list[str] = Field(
        default_factory=list, description="origins allowed by CORS (off when empty)"
    )

    # -- rasters that cannot be used --------------------------------------------------
    on_bad_raster: Literal["refuse", "skip"] = Field(
        "refuse",
        description="refuse: a bad file stops start-up (and fails a reload); "
        "skip: it is left out and reported in /readyz",
    )

    # -- work and limits --------------------------------------------------------------
    workers: int = Field(
        1,
        ge=1,
        le=64,
        description="worker processes serving one port, forked after the rasters are "
        "loaded so they share them (`serve --workers`)",
    )
    request_threads: int = Field(
        2,
        ge=1,
        le=64,
        description="threads per process running requests' work (was COSTRASTERKIT_WORKERS)",
    )
    cache_dir: Path = Field(
        default_factory=default_cache_dir,
        description="folder for landmark tables (memory-mapped, shared by every process "
        "of a host) and, when the package folder is read-only, numba's compiled kernels",
    )
    queue_limit: int = Field(
        16, ge=0, description="requests that may wait for a thread; beyond: 503 overloaded"
    )
    request_timeout_s: float = Field(
        30.0, gt=0, description="longest a request may take; beyond: 504 timeout"
    )
    max_body_bytes: int = Field(2_000_000, ge=1024, description="largest request body")
    graceful_shutdown_s: float = Field(
        10.0, ge=0, description="how long in-flight requests may finish after SIGTERM"
    )
    access_log: bool = Field(True, description="one JSON line per request on stderr")
    fast_lane: bool = Field(
        True,
        description="answer the common single time step (POST .../resistance, no then, "
        "route cached) without FastAPI's routing; off: every request takes the route",
    )
    opentelemetry: bool = Field(
        False,
        description="FastAPI's own OpenTelemetry request spans, metrics and logs, sent to "
        "the providers an OpenTelemetry SDK set up in the process; off, FastAPI does not "
        "look for them (that look costs about 10 us a request)",
    )

    _deprecations: list[str] = PrivateAttr(default_factory=list)

    def __init__(self, **values) -> None:
        notes = []
        old = os.environ.get("COSTRASTERKIT_SEARCH_WORKERS")
        if old is not None and "COSTRASTERKIT_SEARCH_THREADS" not in os.environ:
            values.setdefault("search_threads", old)
            notes.append(
                "COSTRASTERKIT_SEARCH_WORKERS is deprecated and will be removed in the next "
                "release: use COSTRASTERKIT_SEARCH_THREADS"
            )
        if "COSTRASTERKIT_WORKERS" in os.environ and "COSTRASTERKIT_REQUEST_THREADS" not in (
            os.environ
        ):
            notes.append(
                "COSTRASTERKIT_WORKERS now counts worker processes; the threads it used to "
                "count are COSTRASTERKIT_REQUEST_THREADS (set that to silence this warning)"
            )
        super().__init__(**values)
        self._deprecations = notes

    def deprecations(self) -> list[str]:
        """Warnings about renamed settings, for the log once logging is set up."""
        return list(self._deprecations)
