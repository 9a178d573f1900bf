"""Submitting results for scoring, and reading stored evaluations."""
from __future__ import annotations

from functools import partial
from typing import Annotated, Union

import anyio
from fastapi import APIRouter, Body, Depends, Request
from fastapi.responses import Response

from ...errors import LimitExceeded, SubmissionRejected, error_responses
from ...schemas import EvaluationCreate, EvaluationPublic
from ...services.evaluations import Large, create, job_reports, scoring_job, store, stored_document
from ..decimal_json import DecimalRoute
from ..deps import SessionDep, get_optional_participant_id
from ..examples import EVALUATION_EXAMPLES, EvaluationIdPath

router = APIRouter(prefix="/evaluations", tags=["evaluations"], route_class=DecimalRoute)


@router.post(
    "", operation_id="create_evaluations", status_code=201,
    response_model=Union[EvaluationPublic, list[EvaluationPublic]],
    summary="Score one result or a batch", responses=error_responses(400, 401, 403, 404, 413, 422, 503),
)
async def create_evaluations(
    request: Request,
    body: Annotated[Union[EvaluationCreate, list[EvaluationCreate]], Body(description="One result, or a list of them.", openapi_examples=EVALUATION_EXAMPLES)],
    participant_id: Annotated[int | None, Depends(get_optional_participant_id)] = None,
):
    """Score each result against its dataset's reference, store it, and return the report(s) with their id.

    A batch is stored whole or not at all: one bad item rejects the request,
    and its sentence names the item.  The 201 is sent only once the
    evaluations are committed.  With an API key they join the participant's
    history.  A request whose scoring is large (more data points × results
    than the service's ``scoring_queue_size``) is scored as a job on the
    service's queue, like a reference fit: when the queue is full the answer
    is 503 with Retry-After; past the scoring time limit, 422; a client that
    hangs up stops it and nothing is stored.
    """
    settings = request.app.state.settings
    batch = isinstance(body, list)
    items = body if batch else [body]
    if batch and not items:
        raise SubmissionRejected("the batch is empty; send at least one result")
    if len(items) > settings.max_batch:
        raise LimitExceeded(f"a batch holds at most {settings.max_batch} results, got {len(items)}")
    # the blocking work (database; waiting for a scoring worker process) in one thread, a bounded number at a time
    state = request.app.state
    done = await anyio.to_thread.run_sync(
        partial(create, engine=state.engine, items=items, participant_id=participant_id, batch=batch,
                pool=state.scoring_pool, queue_above=settings.scoring_queue_size),
        limiter=state.evaluation_limiter,
    )
    if isinstance(done, Large):
        # a large scoring: a job on the queue like a reference fit, bounded, and stopped when the client hangs up
        plans = done.plans
        answer = await state.jobs.run_async(scoring_job(plans, batch), settings.scoring_timeout_s,
                                            request.is_disconnected)
        if answer is None:      # the client hung up: the job was revoked (stopped if it ran), nothing is stored
            return Response(status_code=499)
        reports = job_reports(answer, settings.scoring_timeout_s)
        ids, text = await anyio.to_thread.run_sync(
            partial(store, engine=state.engine, plans=plans, reports=reports, participant_id=participant_id,
                    batch=batch), limiter=state.evaluation_limiter)
    else:
        ids, text = done
    headers = {} if batch else {"Location": f"/v1/evaluations/{ids[0]}"}
    return Response(text, status_code=201, headers=headers, media_type="application/json")


@router.get("/{evaluation_id}", operation_id="get_evaluation", response_model=EvaluationPublic,
            summary="A stored evaluation", responses=error_responses(404))
def get_evaluation(evaluation_id: EvaluationIdPath, session: SessionDep):
    """The evaluation exactly as it was acknowledged (reports never change)."""
    return Response(stored_document(session=session, evaluation_id=evaluation_id), media_type="application/json")
