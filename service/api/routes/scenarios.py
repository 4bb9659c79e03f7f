"""``/rasters/{name}/scenarios``: obstacles put on a raster during an exercise."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request

from service.api.deps import NameP, PoolDep, reject_unknown_query
from service.api.errors import error_responses
from service.api.schemas.common import ID_PATTERN
from service.api.schemas.scenarios import Deleted, ObstacleSpec, ScenarioInfo, ScenarioPut
from service.api.schemas.scenarios import ScenarioSummary as Summary
from service.errors import (
    InvalidInput,
    ObstacleTooLarge,
    RasterNotFound,
    ScenarioNotFound,
    TooManyObstacles,
    TooManyScenarios,
    UnsupportedCombination,
)
from service.raster.book import Entry, ScenarioBook

router = APIRouter(tags=["scenarios"], dependencies=[Depends(reject_unknown_query)])

ScenarioP = Annotated[str, Path(pattern=ID_PATTERN, description="scenario id")]
ObstacleP = Annotated[str, Path(pattern=ID_PATTERN, description="obstacle id")]
READ_ERRORS = error_responses(RasterNotFound, ScenarioNotFound)
WRITE_ERRORS = error_responses(
    RasterNotFound,
    InvalidInput,
    UnsupportedCombination,
    TooManyObstacles,
    TooManyScenarios,
    ObstacleTooLarge,
)


def _book(request: Request, name: str) -> ScenarioBook:
    state = request.app.state.service
    state.registry.get(name)  # 404 raster_not_found first
    return state.scenarios


def summary(entry: Entry) -> dict:
    derived = entry.derived
    if derived is not None:
        derived.sync_landmarks()  # (starts customising once the raster's tables are ready)
    return {
        "raster": entry.raster,
        "scenario": entry.scenario,
        "stale": entry.stale,
        "landmarks": derived.landmarks if derived else None,
        "landmarks_ready": derived.raster.router.landmarks is not None if derived else False,
        "cells_changed": derived.cells_changed if derived else 0,
        "bytes": derived.nbytes if derived else 0,
        "obstacle_count": len(entry.obstacles),
        "updated": entry.updated,
        "raster_hash": entry.raster_hash,
    }


def describe(entry: Entry) -> dict:
    changes = entry.derived.changes if entry.derived else [None] * len(entry.obstacles)
    obstacles = []
    for spec, change in zip(entry.obstacles, changes):
        changed = None
        if change is not None:
            changed = {
                "cells": change.cells,
                "window": list(change.window) if change.cells else None,
                "cell_list": None if change.list is None else [[c, r] for r, c in change.list],
            }
        obstacles.append({**spec, "changed": changed})
    return {**summary(entry), "obstacles": obstacles}


@router.get(
    "/rasters/{name}/scenarios",
    response_model=list[Summary],
    responses=READ_ERRORS,
    summary="The raster's scenarios",
)
async def list_scenarios(request: Request, name: NameP) -> list[dict]:
    return [summary(e) for e in _book(request, name).entries(name)]


@router.get(
    "/rasters/{name}/scenarios/{scenario}",
    response_model=ScenarioInfo,
    responses=READ_ERRORS,
    summary="One scenario: its obstacles and the cells each changed",
)
async def get_scenario(request: Request, name: NameP, scenario: ScenarioP) -> dict:
    return describe(_book(request, name).entry(name, scenario))


@router.put(
    "/rasters/{name}/scenarios/{scenario}",
    response_model=ScenarioInfo,
    responses=WRITE_ERRORS,
    summary="Put a scenario (replaces its obstacles)",
)
async def put_scenario(
    request: Request, pool: PoolDep, name: NameP, scenario: ScenarioP, body: ScenarioPut
) -> dict:
    """Applies the obstacles in order, writes the scenario to the state database (one
    transaction) and answers once it is stored: a restart keeps it. A cell is changed
    when the obstacle's geometry (lines buffered by width_m / 2, points by radius_m)
    touches it at all."""
    book = _book(request, name)
    obstacles = [o.stored() for o in body.obstacles]
    return describe(await pool.run(book.put, name, scenario, obstacles))


@router.delete(
    "/rasters/{name}/scenarios/{scenario}",
    response_model=Deleted,
    responses=READ_ERRORS,
    summary="Delete a scenario",
)
async def delete_scenario(request: Request, pool: PoolDep, name: NameP, scenario: ScenarioP):
    await pool.run(_book(request, name).delete, name, scenario)
    return {"raster": name, "scenario": scenario, "deleted": True}


@router.put(
    "/rasters/{name}/scenarios/{scenario}/obstacles/{obstacle}",
    response_model=ScenarioInfo,
    responses=WRITE_ERRORS,
    summary="Add or replace one obstacle (the scenario is made if new)",
)
async def put_obstacle(
    request: Request,
    pool: PoolDep,
    name: NameP,
    scenario: ScenarioP,
    obstacle: ObstacleP,
    body: ObstacleSpec,
) -> dict:
    if body.id != obstacle:
        raise InvalidInput(f"the body's id {body.id!r} differs from the path's {obstacle!r}")
    book = _book(request, name)
    return describe(await pool.run(book.put_obstacle, name, scenario, body.stored()))


@router.delete(
    "/rasters/{name}/scenarios/{scenario}/obstacles/{obstacle}",
    response_model=ScenarioInfo,
    responses=READ_ERRORS,
    summary="Remove one obstacle",
)
async def delete_obstacle(
    request: Request, pool: PoolDep, name: NameP, scenario: ScenarioP, obstacle: ObstacleP
) -> dict:
    book = _book(request, name)
    return describe(await pool.run(book.delete_obstacle, name, scenario, obstacle))
