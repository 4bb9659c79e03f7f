"""``POST /rasters/{name}/resistance/batch``: one round trip per simulation time step."""

from __future__ import annotations

import logging
from typing import Any, Literal

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from service.api.deps import LimitsDep, PoolDep, RasterDep, reject_unknown_query
from service.api.errors import describe_validation, error_responses
from service.api.examples import DESTINATION, EXAMPLE, START
from service.api.fastjson import json_response
from service.api.schemas.common import ScenarioId
from service.api.schemas.resistance import ResistanceRequest, ResistanceResponse
from service.errors import BatchTooLarge, CostRasterKitError, InvalidInput
from service.ops import resistance as ops
from service.ops.options import Limits

log = logging.getLogger("costrasterkit")

router = APIRouter(tags=["queries"], dependencies=[Depends(reject_unknown_query)])


class ResistanceBatchRequest(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "queries": [
                        EXAMPLE["resistance"],
                        {
                            **EXAMPLE["resistance"],
                            "start": DESTINATION,
                            "destination": START,
                            "path": "straight",
                            "max_speed_mps": 2,
                        },
                    ]
                }
            ]
        },
    )

    scenario: ScenarioId = None
    queries: list[Any] = Field(
        description="resistance request bodies (the schema of POST /rasters/{name}/resistance),"
        " each validated and answered on its own; at most COSTRASTERKIT_MAX_BATCH"
        " (default 2000) of them. Any JSON value is accepted here: an item that is not a"
        " valid ResistanceRequest fails on its own (ok: false) without failing the batch",
    )


class BatchResult(ResistanceResponse):
    ok: Literal[True] = Field(description="this query was answered")


class BatchError(BaseModel):
    ok: Literal[False] = Field(description="this query failed; the others are unaffected")
    code: str = Field(description="the error code the single request would have had")
    detail: str = Field(description="what was wrong with this query")


class ResistanceBatchResponse(BaseModel):
    raster: str
    scenario: str | None = Field(description="the batch's scenario (each result echoes its own)")
    count: int = Field(description="number of queries")
    answered: int = Field(description="queries with ok = true")
    failed: int = Field(description="queries with ok = false")
    results: list[BatchResult | BatchError] = Field(description="one per query, in order")


@router.post(
    "/rasters/{name}/resistance/batch",
    response_model=ResistanceBatchResponse,
    summary="Terrain resistance for many units in one request",
    responses=error_responses(BatchTooLarge, InvalidInput),
)
async def post_resistance_batch(
    raster: RasterDep,
    pool: PoolDep,
    limits: LimitsDep,
    body: ResistanceBatchRequest,
    request: Request,
) -> Response:
    """Each query is a single resistance request body, answered (`ok: true` plus the
    single response's fields) or refused (`ok: false`, `code`, `detail`) on its own: one
    bad unit does not fail the batch. Results come in the order of the queries.
    Successive time steps of a unit toward the same destination reuse the search.
    """
    limit = limits.max_batch
    if len(body.queries) > limit:
        raise BatchTooLarge(
            f"the batch holds {len(body.queries)} queries, more than the limit of {limit} "
            "(COSTRASTERKIT_MAX_BATCH); split it into several requests"
        )
    # One job on the bounded worker pool (503/504 apply); inside it, units whose route is
    # cached are answered at once and the rest search side by side on the search pool.
    book, name = request.app.state.service.scenarios, raster.name

    def resolve(scenario: str | None):
        """A query's raster: its own scenario, else the batch's (already resolved)."""
        return raster if scenario is None else book.resolve(name, scenario)

    results = await pool.run(
        _answer_all, resolve, limits, body.queries, request.app.state.search_pool, body.scenario
    )
    answered = sum(1 for r in results if r["ok"])
    # Built here from plain floats and ints; skipping response-model re-validation keeps a
    # 1000-unit batch cheap. The schema above documents exactly this shape.
    return json_response(
        {
            "raster": raster.name,
            "scenario": body.scenario,
            "count": len(results),
            "answered": answered,
            "failed": len(results) - answered,
            "results": results,
        }
    )


def _answer_all(resolve, limits: Limits, items: list, search_pool, scenario) -> list[dict]:
    parsed = [_parse(i, item) for i, item in enumerate(items)]
    rasters = [_raster_of(resolve, q) for q in parsed]
    results = [
        _answer(rasters[i], limits, i, q, search=False, scenario=_scenario_of(q, scenario))
        for i, q in enumerate(parsed)
    ]
    pending = [i for i, r in enumerate(results) if r is None]
    if pending:
        answers = search_pool.map(
            lambda i: _answer(
                rasters[i], limits, i, parsed[i], scenario=_scenario_of(parsed[i], scenario)
            ),
            pending,
        )
        for i, r in zip(pending, answers):
            results[i] = r
    return results


def _scenario_of(q, scenario: str | None) -> str | None:
    own = getattr(q, "scenario", None)
    return own if own is not None else scenario


def _raster_of(resolve, q):
    """The query's raster, or the error its scenario gives (an entry of its own)."""
    if isinstance(q, dict):
        return None
    try:
        return resolve(q.scenario)
    except CostRasterKitError as exc:
        return _error(exc.code, exc.detail)


def _parse(index: int, item: Any) -> ResistanceRequest | dict:
    """The query, or its error entry."""
    if not isinstance(item, dict):
        return _error(
            InvalidInput.code, f"queries[{index}] must be a JSON object, got {type(item).__name__}"
        )
    try:
        return ResistanceRequest.model_validate(item)
    except ValidationError as exc:
        return _error(InvalidInput.code, f"queries[{index}]: {describe_validation(exc.errors())}")


def _error(code: str, detail: str) -> dict:
    return {"ok": False, "code": code, "detail": detail}


def _answer(
    raster,
    limits: Limits,
    index: int,
    q: ResistanceRequest | dict,
    search: bool = True,
    scenario: str | None = None,
):
    """The entry for one query; ``None`` if ``search`` is false and it needs one."""
    if isinstance(q, dict):
        return q
    if isinstance(raster, dict):  # its scenario failed
        return raster
    options = q.route_options()
    step = {
        "time_step_s": q.time_step_s,
        "max_speed_mps": q.max_speed_mps,
        "path": q.path,
        "crs": q.crs,
    }
    try:
        if q.then:  # several legs: walked in full, off the event loop
            if not search:
                return None
            return {
                "ok": True,
                "scenario": scenario,
                **ops.resistance_along(
                    raster, q.start, q.destination, options, limits, then=q.then, **step
                ),
            }
        return {
            "ok": True,
            "scenario": scenario,
            **ops.resistance(
                raster, q.start, q.destination, options, limits, search=search, **step
            ),
        }
    except ops.SearchNeeded:
        return None
    except CostRasterKitError as exc:
        return _error(exc.code, exc.detail)
    except Exception:  # one unit's failure must not fail the others
        log.exception("unhandled error on batch query %d for raster %r", index, raster.name)
        return _error("internal_error", "internal error; the server log has details")
