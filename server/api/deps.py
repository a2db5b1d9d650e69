"""Request dependencies: one session owning the transaction, the study, the participant.

The sessions use ``scope="function"``: the transaction is committed *before* the response is
sent, so a client never sees success for data that is not stored.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Path, Request
from sqlalchemy.orm import Session

from server.db.engine import Database
from server.definition.loader import LoadedStudy
from server.services.context import ParticipantContext, load_participant

Token = Annotated[str, Path(min_length=16, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")]


def _database(request: Request) -> Database:
    database = request.app.state.db
    assert isinstance(database, Database)
    return database


def write_session(request: Request) -> Iterator[Session]:
    """A session in a write transaction (``BEGIN IMMEDIATE`` on SQLite), committed on success."""
    with _database(request).write() as session:
        yield session


def read_session(request: Request) -> Iterator[Session]:
    """A session in a read-only transaction."""
    with _database(request).read() as session:
        yield session


WriteSession = Annotated[Session, Depends(write_session, scope="function")]
ReadSession = Annotated[Session, Depends(read_session, scope="function")]


def current_study(request: Request) -> LoadedStudy:
    """The study new participants join."""
    study = request.app.state.study
    assert isinstance(study, LoadedStudy)
    return study


CurrentStudy = Annotated[LoadedStudy, Depends(current_study)]


def participant_to_write(token: Token, session: WriteSession) -> ParticipantContext:
    """The participant for a write request, row-locked; 404 for an unknown token."""
    return load_participant(session, token, for_update=True)


def participant_to_read(token: Token, session: ReadSession) -> ParticipantContext:
    """The participant for a read request; 404 for an unknown token."""
    return load_participant(session, token, for_update=False)


WriteParticipant = Annotated[ParticipantContext, Depends(participant_to_write)]
ReadParticipant = Annotated[ParticipantContext, Depends(participant_to_read)]
