"""The map page at ``/`` and ``/map``: static files that use only the public API."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

STATIC = Path(__file__).resolve().parents[2] / "static"

router = APIRouter(include_in_schema=False)


@router.get("/")
@router.get("/map")
def map_page() -> FileResponse:
    return FileResponse(STATIC / "index.html", media_type="text/html")


def install(app: FastAPI) -> None:
    """The page's routes and its ``/static`` files."""
    app.include_router(router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
