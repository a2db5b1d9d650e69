"""The participant API: join, read the current stage, and one POST per thing a participant does.

Each handler calls one function of ``server.services.participants`` in a worker thread (the
robot's planning is CPU-bound), one participant request at a time per process (``Turns``);
every POST answers with what the page needs next.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Request, Response
from pydantic import BaseModel, ConfigDict

from server.api.deps import (
    Authorization,
    CurrentStudy,
    Db,
    Limits,
    Token,
    Turns,
    authenticate,
    client_address,
    held_tokens,
    remember_session,
)
from server.api.errors import responses
from server.schemas import (
    ComprehensionIn,
    ConsentIn,
    DeviceIn,
    JoinedView,
    JoinIn,
    ParticipantView,
    QuestionnaireIn,
    StepIn,
    StepOutcome,
    SurveyIn,
)
from server.services import events, participants

router = APIRouter(prefix="/api/participants", tags=["participants"])

Seq = Annotated[int, Path(ge=0, le=1_000_000)]
BlockIndex = Annotated[int, Path(ge=0, le=100)]
WRITE_ERRORS = responses(400, 404, 409, 413, 422, 503)


JOIN_ERRORS = responses(400, 401, 404, 409, 413, 422, 429, 503)


@router.post(
    "",
    status_code=201,
    response_model=JoinedView,
    responses={
        200: {"model": JoinedView, "description": "The session resumed (a retry or a rejoin)"},
        **JOIN_ERRORS,
    },
)
async def join(
    body: JoinIn,
    request: Request,
    response: Response,
    study: CurrentStudy,
    db: Db,
    turns: Turns,
    limits: Limits,
    authorization: Authorization = None,
) -> JoinedView:
    """Join the study, or resume this browser's session (``server.services.participants.join``).

    The answer carries the participant's token (their only key) and sets the browser's session
    cookie. Without the experimenter's token the join counts towards the client address's join
    limit (429 beyond it) and may not set ``kind``. Known recruitment ids from a browser that
    does not hold their session are a 409 (logged), never their token. Should the join be
    stored and its view fail, the client gets a 503: a retry with the same ``token`` resumes it.
    """
    address = client_address(request)
    held = held_tokens(request)

    def work() -> JoinedView:
        if body.kind is not None:
            authenticate(db, limits, address, authorization)
        else:
            limits.join(address)
        return participants.join(db, study, body, held)

    answer = await turns.run(work)
    remember_session(request, response, answer.token)
    response.status_code = 200 if answer.resumed else 201
    return answer


@router.get("/{token}", response_model=ParticipantView, responses=responses(404, 422, 503))
async def read(token: Token, db: Db, turns: Turns) -> ParticipantView:
    """Everything the page needs to render the participant's current stage (a reload resumes here)."""
    return await turns.run(lambda: participants.read(db, token))


@router.post("/{token}/consent", response_model=ParticipantView, responses=WRITE_ERRORS)
async def consent(token: Token, request: ConsentIn, db: Db, turns: Turns) -> ParticipantView:
    """Give (or refuse) consent."""
    return await turns.run(lambda: participants.consent(db, token, request.consent))


@router.post("/{token}/device", response_model=ParticipantView, responses=WRITE_ERRORS)
async def device(token: Token, request: DeviceIn, db: Db, turns: Turns) -> ParticipantView:
    """Report the browser's window, screen, pointer and time zone; a device the study rules out ends here."""
    return await turns.run(lambda: participants.report_device(db, token, request))


@router.post("/{token}/instructions", response_model=ParticipantView, responses=WRITE_ERRORS)
async def instructions(token: Token, db: Db, turns: Turns) -> ParticipantView:
    """Confirm the instructions were read; the first training task opens."""
    return await turns.run(lambda: participants.finish_instructions(db, token))


@router.post("/{token}/steps/{seq}", response_model=StepOutcome, responses=WRITE_ERRORS)
async def step(token: Token, seq: Seq, request: StepIn, db: Db, turns: Turns) -> StepOutcome:
    """Submit the human's action for the open step ``seq``; a retry with the same action is safe."""
    return await turns.run(
        lambda: participants.submit_step(db, token, seq, request.action, request.response_time_ms)
    )


@router.post("/{token}/comprehension", response_model=ParticipantView, responses=WRITE_ERRORS)
async def comprehension(token: Token, request: ComprehensionIn, db: Db, turns: Turns) -> ParticipantView:
    """Answer the comprehension check; the answer says which items were wrong, or opens the first partner."""
    return await turns.run(
        lambda: participants.submit_comprehension(
            db, token, request.attempt, request.answers, request.response_time_ms
        )
    )


@router.post("/{token}/surveys/{block}", response_model=ParticipantView, responses=WRITE_ERRORS)
async def survey(token: Token, block: BlockIndex, request: SurveyIn, db: Db, turns: Turns) -> ParticipantView:
    """Answer the Likert items about the partner of ``block``; the next partner starts."""
    return await turns.run(lambda: participants.submit_survey(db, token, block, request.answers))


@router.post("/{token}/questionnaire", response_model=ParticipantView, responses=WRITE_ERRORS)
async def questionnaire(token: Token, request: QuestionnaireIn, db: Db, turns: Turns) -> ParticipantView:
    """Answer the final questionnaire; the answer shows the completion code once all is stored."""
    return await turns.run(lambda: participants.submit_questionnaire(db, token, request.answers))


class EventIn(BaseModel):
    """One thing the participant's browser saw happen (``static/events.js`` sends them)."""

    model_config = ConfigDict(extra="forbid")

    kind: events.BrowserEvent


class EventStored(BaseModel):
    """Whether the event was stored (``false`` once the participant's log is full)."""

    stored: bool


@router.post("/{token}/events", status_code=202, response_model=EventStored, responses=WRITE_ERRORS)
async def event(token: Token, request: EventIn, db: Db, turns: Turns) -> EventStored:
    """Log a page load, reload, the page hidden or shown, or focus lost or regained."""
    return EventStored(stored=await turns.run(lambda: participants.log_event(db, token, request.kind)))
