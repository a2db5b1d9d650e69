"""What the participant API does: one function per thing a participant does, each its own unit of work.

Each function opens the transactions it needs on the ``Database`` it is given, commits before
it returns (a client never sees success for data that is not stored) and answers with what the
page needs next. How a transaction is stored on the database behind it is the ``Database``'s
choice (``Database.decide_then_write``), never the caller's.
"""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy.orm import Session

from server.db.engine import Database, Decided
from server.definition.loader import LoadedStudy
from server.schemas import (
    ComprehensionAnswerIn,
    DeviceIn,
    JoinedView,
    JoinIn,
    ParticipantView,
    QuestionnaireAnswerIn,
    StepOutcome,
    SurveyAnswerIn,
)
from server.services import answers, events, flow, joining, screening, views
from server.services.context import (
    ParticipantContext,
    joined_participant,
    load_participant,
    reading,
    writing,
)
from server.services.errors import OpenElsewhereError


def join(db: Database, study: LoadedStudy, request: JoinIn, held: Sequence[str]) -> JoinedView:
    """Join ``study``, or resume the session of a browser holding the tokens ``held`` (``joining.join``).

    The view is read after the join is stored, so that the participant's games are built
    outside the write transaction (on SQLite, outside every worker's write gate). The read is by
    id, so a hand-over in between (another worker) cannot make it miss. Should the read fail,
    the join stays stored and the error reaches the client as if the reply had been lost: a
    retry with the same ``token`` resumes it.
    """
    with db.write() as session:
        joined = joining.join(session, study, request, held)
    if isinstance(joined, joining.Refused):
        raise OpenElsewhereError(
            "this study is already open in another browser or on another device: continue there, "
            "or ask the researcher to move your session to this browser"
        )
    with db.read() as session:
        ctx = joined_participant(session, joined.participant_id)
        view = views.participant_view(session, ctx)
    return JoinedView(token=joined.token, url=f"/p/{joined.token}", resumed=joined.resumed, view=view)


def read(db: Database, token: str) -> ParticipantView:
    """Everything the page needs to render the participant's current stage."""
    with reading(db, token) as (session, ctx):
        return views.participant_view(session, ctx)


def consent(db: Database, token: str, agree: bool) -> ParticipantView:
    """Give (or refuse) consent (``flow.consent``)."""
    with writing(db, token) as (session, ctx):
        flow.consent(session, ctx, agree)
        return views.participant_view(session, ctx)


def report_device(db: Database, token: str, report: DeviceIn) -> ParticipantView:
    """Report the browser's device (``screening.report_device``)."""
    with writing(db, token) as (session, ctx):
        screening.report_device(session, ctx, report)
        return views.participant_view(session, ctx)


def finish_instructions(db: Database, token: str) -> ParticipantView:
    """Confirm the instructions were read (``flow.finish_instructions``)."""
    with writing(db, token) as (session, ctx):
        flow.finish_instructions(session, ctx)
        return views.participant_view(session, ctx)


def submit_step(
    db: Database, token: str, seq: int, action: int, response_time_ms: float | None
) -> StepOutcome:
    """Submit the human's ``action`` for the open step ``seq`` (``flow.submit_step``); a retry is safe.

    A move that continues its block may be decided from what is stored and written afterwards,
    as long as the step is still open and ``token`` still the participant's
    (``flow.continuing_writes``); a move that ends a block, a retry, or one that lost a race
    with another tab is decided and written in one write transaction. The ``Database`` chooses
    between the two (``Database.decide_then_write``); both store the same rows.
    """

    def decide(session: Session) -> Decided[StepOutcome] | None:
        ctx = load_participant(session, token, for_update=False)
        move = flow.decide_move(session, ctx, seq, action, response_time_ms)
        if move is None or move.opened is None:
            return None
        answer = _outcome(session, ctx, flow.Submitted(move.done, [*move.rows, move.opened.step]))
        return Decided(answer, flow.continuing_writes(ctx, token, move))

    def write(session: Session) -> StepOutcome:
        ctx = load_participant(session, token, for_update=True)
        return _outcome(session, ctx, flow.submit_step(session, ctx, seq, action, response_time_ms))

    return db.decide_then_write(decide, write)


def _outcome(session: Session, ctx: ParticipantContext, stored: flow.Submitted) -> StepOutcome:
    result = views.step_result(ctx.plans[stored.row.block_index], stored.row)
    return StepOutcome(result=result, view=views.participant_view(session, ctx, stored.block_rows))


def submit_comprehension(
    db: Database,
    token: str,
    attempt: int,
    given: list[ComprehensionAnswerIn],
    response_time_ms: float | None,
) -> ParticipantView:
    """Answer the comprehension check (``screening.submit_comprehension``)."""
    with writing(db, token) as (session, ctx):
        screening.submit_comprehension(session, ctx, attempt, given, response_time_ms)
        return views.participant_view(session, ctx)


def submit_survey(db: Database, token: str, block: int, given: list[SurveyAnswerIn]) -> ParticipantView:
    """Answer the Likert items about the partner of ``block`` (``answers.submit_survey``)."""
    with writing(db, token) as (session, ctx):
        answers.submit_survey(session, ctx, block, given)
        return views.participant_view(session, ctx)


def submit_questionnaire(db: Database, token: str, given: list[QuestionnaireAnswerIn]) -> ParticipantView:
    """Answer the final questionnaire (``answers.submit_questionnaire``)."""
    with writing(db, token) as (session, ctx):
        answers.submit_questionnaire(session, ctx, given)
        return views.participant_view(session, ctx)


def log_event(db: Database, token: str, kind: events.BrowserEvent) -> bool:
    """Log what the participant's browser saw happen; ``False`` once their log is full."""
    with writing(db, token) as (session, ctx):
        return events.log_browser_event(session, ctx.participant, kind)
