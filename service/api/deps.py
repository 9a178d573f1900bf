"""Dependencies shared by the routes, as ``Annotated`` aliases (FastAPI template style)."""
from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

import anyio

from fastapi import Depends, Request, Security
from fastapi.security import APIKeyHeader
from sqlalchemy.orm import Session

from ..config import Settings
from ..errors import AuthenticationRequired
from ..models import Participant
from .. import crud

__all__ = ["SessionDep", "SettingsDep", "ParticipantDep", "OptionalParticipantDep", "api_key_header",
           "get_optional_participant_id"]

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


async def get_optional_participant_id(
    request: Request, key: Annotated[str | None, Security(api_key_header)] = None,
) -> int | None:
    """The participant id of the API key sent, if any, looked up on a Core connection in a worker thread.

    For routes that do their blocking work in one thread hop of their own
    (POST /v1/evaluations): the key is still checked before the body, so a bad
    key is a 401 first, as with :func:`get_optional_participant`.
    """
    if key is None:
        return None

    def lookup():
        with request.app.state.engine.connect() as conn:
            return crud.participant_id_by_key(connection=conn, key=key)

    return await anyio.to_thread.run_sync(lookup)


def get_participant(participant: Annotated[Participant | None, Depends(get_optional_participant)]) -> Participant:
    if participant is None:
        raise AuthenticationRequired("this request needs a participant's API key in the X-API-Key header")
    return participant


OptionalParticipantDep = Annotated[Participant | None, Depends(get_optional_participant)]
ParticipantDep = Annotated[Participant, Depends(get_participant)]
