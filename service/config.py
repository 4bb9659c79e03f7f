"""Settings: raster folder, host/port and limits, from the CLI or ``COSTRASTERKIT_*`` env."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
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
