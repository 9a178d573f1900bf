"""The service's app with one more route for ``benchmarks/load.py --store-baseline``: an evaluation without scoring.

``POST /v1/bench/store`` takes the body of ``POST /v1/evaluations`` and runs
that route's own handler: the same validation, dependency, worker thread,
dataset lookup, report assembly, transaction and commit; only the comparison
itself is replaced by the dataset's first real report, kept in memory.  Its throughput
is what the framework and the durable store cost without the scoring, so the
benchmark can say how much the scoring adds.  Never part of the service:
uvicorn loads this factory only in the benchmark
(``uvicorn load_app:create_app --factory --app-dir benchmarks``).
"""
from __future__ import annotations

from contextvars import ContextVar
from typing import Annotated, Union

from fastapi import APIRouter, Body, Depends, Request

from service.api.decimal_json import DecimalRoute
from service.api.deps import get_optional_participant_id
from service.api.routes.evaluations import create_evaluations
from service.main import create_app as create_service_app
from service.schemas import EvaluationCreate
from service.services import scoring
from service.services.scoring_pool import ScoringPool

_UNSCORED: ContextVar[bool] = ContextVar("unscored", default=False)
_REPORTS: dict = {}
_real_score = scoring.score


def _score(**kw):
    """The real comparison, except inside /v1/bench/store: there the dataset's first report, copied."""
    if not _UNSCORED.get():
        return _real_score(**kw)
    key = kw["dataset"].get("id")
    if key not in _REPORTS:
        _REPORTS[key] = _real_score(**kw)
    return dict(_REPORTS[key])


def _pool_score(self, **kw):
    """The same for the scoring worker processes: inside /v1/bench/store the first report, computed there once."""
    if not _UNSCORED.get():
        return _real_pool_score(self, **kw)
    key = kw["dataset"].get("id")
    if key not in _REPORTS:
        _REPORTS[key] = _real_pool_score(self, **kw)
    return dict(_REPORTS[key])


scoring.score = _score
_real_pool_score = ScoringPool.score
ScoringPool.score = _pool_score
router = APIRouter(route_class=DecimalRoute)


@router.post("/v1/bench/store", status_code=201, include_in_schema=False)
async def store(
    request: Request,
    body: Annotated[Union[EvaluationCreate, list[EvaluationCreate]], Body()],
    participant_id: Annotated[int | None, Depends(get_optional_participant_id)] = None,
):
    """POST /v1/evaluations' own handler, with the comparison taken from memory."""
    token = _UNSCORED.set(True)       # copied into the worker thread with the rest of the context
    try:
        return await create_evaluations(request, body, participant_id)
    finally:
        _UNSCORED.reset(token)


def create_app():
    app = create_service_app()
    app.include_router(router)
    return app
