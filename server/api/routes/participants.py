"""The participant API: join, read the current stage, and one POST per thing a participant does.

Every handler is a plain ``def`` (run in a worker thread; the robot's planning is CPU-bound)
and every POST answers with what the page needs next.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path
from pydantic import BaseModel, ConfigDict

from server.api.deps import CurrentStudy, Db, Token, reading, writing
from server.api.errors import responses
from server.schemas import (
    ConsentIn,
    JoinedView,
    JoinIn,
    ParticipantView,
    QuestionnaireIn,
    StepIn,
    StepOutcome,
    SurveyIn,
)
from server.services import answers, events, flow, views

router = APIRouter(prefix="/api/participants", tags=["participants"])

Seq = Annotated[int, Path(ge=0, le=1_000_000)]
BlockIndex = Annotated[int, Path(ge=0, le=100)]
WRITE_ERRORS = responses(400, 404, 409, 413, 422, 503)


@router.post("", status_code=201, response_model=JoinedView, responses=responses(413, 422, 503))
def join(request: JoinIn, study: CurrentStudy, db: Db) -> JoinedView:
    """Join the study; the answer carries the participant's token (their only key)."""
    with db.write() as session:
        token, ctx = flow.join(session, study, request)
        return JoinedView(token=token, url=f"/p/{token}", view=views.participant_view(session, ctx))


@router.get("/{token}", response_model=ParticipantView, responses=responses(404, 422, 503))
def read(token: Token, db: Db) -> ParticipantView:
    """Everything the page needs to render the participant's current stage (a reload resumes here)."""
    with reading(db, token) as (session, ctx):
        return views.participant_view(session, ctx)


@router.post("/{token}/consent", response_model=ParticipantView, responses=WRITE_ERRORS)
def consent(token: Token, request: ConsentIn, db: Db) -> ParticipantView:
    """Give (or refuse) consent."""
    with writing(db, token) as (session, ctx):
        flow.consent(session, ctx, request.consent)
        return views.participant_view(session, ctx)


@router.post("/{token}/instructions", response_model=ParticipantView, responses=WRITE_ERRORS)
def instructions(token: Token, db: Db) -> ParticipantView:
    """Confirm the instructions were read; the first training task opens."""
    with writing(db, token) as (session, ctx):
        flow.finish_instructions(session, ctx)
        return views.participant_view(session, ctx)


@router.post("/{token}/steps/{seq}", response_model=StepOutcome, responses=WRITE_ERRORS)
def step(token: Token, seq: Seq, request: StepIn, db: Db) -> StepOutcome:
    """Submit the human's action for the open step ``seq``; a retry with the same action is safe."""
    with writing(db, token) as (session, ctx):
        stored = flow.submit_step(session, ctx, seq, request.action, request.response_time_ms)
        result = views.step_result(ctx.plans[stored.row.block_index], stored.row)
        return StepOutcome(result=result, view=views.participant_view(session, ctx, stored.block_rows))


@router.post("/{token}/surveys/{block}", response_model=ParticipantView, responses=WRITE_ERRORS)
def survey(token: Token, block: BlockIndex, request: SurveyIn, db: Db) -> ParticipantView:
    """Answer the Likert items about the partner of ``block``; the next partner starts."""
    with writing(db, token) as (session, ctx):
        answers.submit_survey(session, ctx, block, request.answers)
        return views.participant_view(session, ctx)


@router.post("/{token}/questionnaire", response_model=ParticipantView, responses=WRITE_ERRORS)
def questionnaire(token: Token, request: QuestionnaireIn, db: Db) -> ParticipantView:
    """Answer the final questionnaire; the answer shows the completion code once all is stored."""
    with writing(db, token) as (session, ctx):
        answers.submit_questionnaire(session, ctx, request.answers)
        return views.participant_view(session, ctx)


class EventIn(BaseModel):
    """One thing the participant's browser saw happen (``static/events.js`` sends them)."""

    model_config = ConfigDict(extra="forbid")

    kind: events.BrowserEvent


class EventStored(BaseModel):
    """Whether the event was stored (``false`` once the participant's log is full)."""

    stored: bool


@router.post("/{token}/events", status_code=202, response_model=EventStored, responses=WRITE_ERRORS)
def event(token: Token, request: EventIn, db: Db) -> EventStored:
    """Log a page load, reload, the page hidden or shown, or focus lost or regained."""
    with writing(db, token) as (session, ctx):
        return EventStored(stored=events.log_browser_event(session, ctx.participant, request.kind))
