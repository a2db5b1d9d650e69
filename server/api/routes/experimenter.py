"""The experimenter's routes, behind the bearer token printed at first start."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Header, Query

from server.api.deps import ReadSession
from server.api.errors import responses
from server.schemas import ParticipantSummary
from server.services.experimenter import check_token, list_participants

router = APIRouter(prefix="/api/experimenter", tags=["experimenter"])


def experimenter(
    session: ReadSession, authorization: Annotated[str | None, Header(max_length=200)] = None
) -> None:
    """401 unless the request carries ``Authorization: Bearer <experimenter token>``."""
    scheme, _, token = (authorization or "").partition(" ")
    check_token(session, token.strip() if scheme.lower() == "bearer" else None)


@router.get(
    "/participants",
    response_model=list[ParticipantSummary],
    dependencies=[Depends(experimenter)],
    responses=responses(401, 422, 503),
)
def participants(
    session: ReadSession,
    limit: Annotated[int, Query(ge=1, le=1000)] = 200,
    offset: Annotated[int, Query(ge=0)] = 0,
) -> list[ParticipantSummary]:
    """Every participant, newest first."""
    return list_participants(session, limit=limit, offset=offset)
