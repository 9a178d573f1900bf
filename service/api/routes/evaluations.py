"""Submitting results for scoring, and reading stored evaluations."""
from __future__ import annotations

from typing import Annotated, Union

from fastapi import APIRouter, Body
from fastapi.responses import JSONResponse, Response

from ...errors import LimitExceeded, SubmissionRejected, error_responses
from ...schemas import EvaluationCreate, EvaluationPublic
from ...services.evaluations import stored_document, submit
from ..decimal_json import DecimalRoute
from ..deps import OptionalParticipantDep, SessionDep, SettingsDep

router = APIRouter(prefix="/evaluations", tags=["evaluations"], route_class=DecimalRoute)


@router.post(
    "", operation_id="create_evaluations", status_code=201,
    response_model=Union[EvaluationPublic, list[EvaluationPublic]],
    summary="Score one result or a batch", responses=error_responses(400, 401, 403, 404, 413),
)
def create_evaluations(
    session: SessionDep, settings: SettingsDep, participant: OptionalParticipantDep,
    body: Annotated[Union[EvaluationCreate, list[EvaluationCreate]], Body(description="One result, or a list of them.")],
):
    """Score each result against its dataset's reference, store it, and return the report(s) with their id.

    A batch is stored whole or not at all: one bad item rejects the request,
    and its sentence names the item.  The 201 is sent only once the
    evaluations are committed.  With an API key they join the participant's
    history.
    """
    batch = isinstance(body, list)
    items = body if batch else [body]
    if batch and not items:
        raise SubmissionRejected("the batch is empty; send at least one result")
    if len(items) > settings.max_batch:
        raise LimitExceeded(f"a batch holds at most {settings.max_batch} results, got {len(items)}")
    docs = submit(session=session, items=items, participant_id=participant.id if participant else None, batch=batch)
    headers = {} if batch else {"Location": f"/v1/evaluations/{docs[0]['id']}"}
    return JSONResponse(docs if batch else docs[0], status_code=201, headers=headers)


@router.get("/{evaluation_id}", operation_id="get_evaluation", response_model=EvaluationPublic,
            summary="A stored evaluation", responses=error_responses(404))
def get_evaluation(evaluation_id: str, session: SessionDep):
    """The evaluation exactly as it was acknowledged (reports never change)."""
    return Response(stored_document(session=session, evaluation_id=evaluation_id), media_type="application/json")
