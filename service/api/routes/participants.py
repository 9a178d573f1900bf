"""The calling participant and its history."""
from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Query

from ... import crud
from ...errors import error_responses
from ...schemas import EvaluationsPublic, ParticipantPublic
from ..deps import ParticipantDep, SessionDep

router = APIRouter(prefix="/participants", tags=["participants"])


@router.get("/me", operation_id="get_current_participant", response_model=ParticipantPublic,
            summary="Who the API key belongs to", responses=error_responses(401))
def get_me(participant: ParticipantDep) -> ParticipantPublic:
    """The participant identified by the X-API-Key header."""
    return ParticipantPublic(id=participant.id, name=participant.name, created_at=participant.created_at)


@router.get("/me/evaluations", operation_id="list_my_evaluations", response_model=EvaluationsPublic,
            summary="The caller's evaluations", responses=error_responses(401))
def list_my_evaluations(
    participant: ParticipantDep, session: SessionDep,
    limit: Annotated[int, Query(ge=1, le=1000, description="Page size, at most 1000.")] = 100,
    offset: Annotated[int, Query(ge=0, le=10**9, description="Entries to skip.")] = 0,
):
    """Every evaluation submitted with this API key (open submissions and test runs), newest first."""
    rows, count = crud.list_participant_evaluations(session=session, participant_id=participant.id, limit=limit, offset=offset)
    return {"data": [json.loads(r.document) for r in rows], "count": count, "limit": limit, "offset": offset}
