"""Dependencies shared by the routes, as ``Annotated`` aliases (FastAPI template style)."""
from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Request, Security
from fastapi.security import APIKeyHeader
from sqlalchemy.orm import Session

from ..config import Settings
from ..errors import AuthenticationRequired
from ..models import Participant
from .. import crud

__all__ = ["SessionDep", "SettingsDep", "ParticipantDep", "OptionalParticipantDep", "api_key_header"]

api_key_header = APIKeyHeader(
    name="X-API-Key", auto_error=False, description="A participant's API key, as printed by `fitref participants add`."
)


def get_session(request: Request) -> Iterator[Session]:
    with request.app.state.sessionmaker() as session:
        yield session


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


SessionDep = Annotated[Session, Depends(get_session)]
SettingsDep = Annotated[Settings, Depends(get_settings)]


def get_optional_participant(session: SessionDep, key: Annotated[str | None, Security(api_key_header)]) -> Participant | None:
    if key is None:
        return None
    return crud.participant_by_key(session=session, key=key)


def get_participant(participant: Annotated[Participant | None, Depends(get_optional_participant)]) -> Participant:
    if participant is None:
        raise AuthenticationRequired("this request needs a participant's API key in the X-API-Key header")
    return participant


OptionalParticipantDep = Annotated[Participant | None, Depends(get_optional_participant)]
ParticipantDep = Annotated[Participant, Depends(get_participant)]
