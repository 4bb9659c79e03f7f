"""Settings: raster folder, host/port and limits, from the CLI or ``COSTRASTERKIT_*`` env."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

#: The repository's ``rasters/`` folder (holds the embedded default raster).
REPO_RASTERS = Path(__file__).resolve().parents[1] / "rasters"


class Settings(BaseSettings):
    """Everything the process can be told; env names are ``COSTRASTERKIT_<FIELD>``."""

    model_config = SettingsConfigDict(env_prefix="COSTRASTERKIT_", extra="ignore")

    rasters: Path = Field(REPO_RASTERS, description="folder whose *.tif files are loaded")
    profiles: Path | None = Field(
        None, description="unit-class profiles for the folder's *.layers stacks "
        "(default: <rasters>/profiles)",
    )
    host: str = Field("127.0.0.1", description="bind address (loopback by default)")
    port: int = Field(8000, ge=0, le=65535)
    default_max_cost: int = Field(90, ge=1, le=65535, description="when a file has no tag")
    max_path_cells: int = Field(
        5_000_000, ge=1, description="longest path (in cells) a response may list"
    )
    warm_kernels: bool = Field(True, description="compile numba kernels at start-up")

    # -- access ---------------------------------------------------------------------
    token: SecretStr | None = Field(
        None, description="bearer token; when set, every endpoint but /healthz needs it, "
                          "and admin endpoints always do")
    cors_origins: list[str] = Field(
        default_factory=list, description="origins allowed by CORS (off when empty)")

    # -- rasters that cannot be used --------------------------------------------------
    on_bad_raster: Literal["refuse", "skip"] = Field(
        "refuse", description="refuse: a bad file stops start-up (and fails a reload); "
                              "skip: it is left out and reported in /readyz")

    # -- work and limits --------------------------------------------------------------
    workers: int = Field(2, ge=1, le=64, description="threads doing route searches")
    queue_limit: int = Field(
        16, ge=0, description="requests that may wait for a worker; beyond: 503 overloaded")
    request_timeout_s: float = Field(
        30.0, gt=0, description="longest a request may take; beyond: 504 timeout")
    max_body_bytes: int = Field(2_000_000, ge=1024, description="largest request body")
    graceful_shutdown_s: float = Field(
        10.0, ge=0, description="how long in-flight requests may finish after SIGTERM")
    access_log: bool = Field(True, description="one JSON line per request on stderr")
