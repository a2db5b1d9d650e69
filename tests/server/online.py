"""An online study for tests (SMALL_STUDY with codes, a comprehension check, a device rule, a bonus
and a time limit) and the flow functions that drive a participant through it in-process."""

from __future__ import annotations

from server.db.engine import Database
from server.definition.loader import LoadedStudy
from server.schemas import ComprehensionAnswerIn, JoinIn, QuestionnaireAnswerIn, SurveyAnswerIn
from server.services import answers, flow, joining, screening, views
from server.services.context import reading, writing
from tests.server.helpers import SMALL_STUDY

CODES = """[completion]
code = "DONE1"
declined_code = "NOCONSENT1"
device_code = "DEVICE1"
comprehension_code = "CHECK1"
timed_out_code = "TIME1"
redirect_url = "https://app.prolific.com/submissions/complete?cc={code}"
"""

CHECK = """
[comprehension]
max_failures = 2

[[comprehension.items]]
key = "heavy"
text = "A heavy box chosen alone?"
choices = ["stays", "moves"]
answer = "stays"
explanation = "Heavy boxes need both arms."

[[comprehension.items]]
key = "goal"
text = "Aim for?"
choices = ["team score", "own points"]
answer = "team score"
explanation = "The team score counts."

[device]
min_width = 800
min_height = 500
allow_touch_only = false

[bonus]
per_point = 0.01
maximum = 1.5

[timing]
estimated_minutes = 12
time_limit_minutes = 30
"""

ONLINE_STUDY = (
    SMALL_STUDY.replace(
        '[completion]\ncode = "TEST-CODE"\nredirect_url = "https://example.org/done"\n', CODES
    ).replace('consent = "Do you agree?"', 'consent = "About {estimated_minutes} minutes. {bonus}"')
    + CHECK
)
RIGHT = {"heavy": "stays", "goal": "team score"}
WRONG = {"heavy": "moves", "goal": "team score"}
DESKTOP = {
    "user_agent": "Mozilla/5.0 (X11; Linux x86_64) Chrome/156.0",
    "viewport_width": 1280,
    "viewport_height": 800,
    "screen_width": 1920,
    "screen_height": 1080,
    "pixel_ratio": 1.0,
    "touch_points": 0,
    "fine_pointer": True,
    "time_zone": "Europe/London",
    "utc_offset_minutes": 0,
}


def join(db: Database, study: LoadedStudy, pid: str = "P1", *, bot: bool = False) -> str:
    with db.write() as session:
        joined = joining.join(
            session, study, JoinIn(prolific_pid=pid, study_id="S", kind="bot" if bot else None), []
        )
    assert isinstance(joined, joining.Joined)
    return joined.token


def view_of(db: Database, token: str) -> views.ParticipantView:
    with reading(db, token) as (session, ctx):
        return views.participant_view(session, ctx)


def through_training(db: Database, token: str) -> None:
    """Consent, instructions, and every training step as guided."""
    with writing(db, token) as (session, ctx):
        flow.consent(session, ctx, True)
    with writing(db, token) as (session, ctx):
        flow.finish_instructions(session, ctx)
    while (view := view_of(db, token)).stage == "training":
        task = view.task
        assert task is not None and task.guide is not None
        assert [a.index for a in task.actions if a.available] == [task.guide.action]
        with writing(db, token) as (session, ctx):
            flow.submit_step(session, ctx, task.open_step, task.guide.action, 500.0)


def attempt(db: Database, token: str, attempt: int, answers: dict[str, str]) -> views.ParticipantView:
    given = [ComprehensionAnswerIn(item=k, choice=v) for k, v in answers.items()]
    with writing(db, token) as (session, ctx):
        screening.submit_comprehension(session, ctx, attempt, given, 1000.0)
    return view_of(db, token)


def play_to_the_questionnaire(db: Database, token: str) -> float:
    """Play every partner round (the first open action each step) and answer every survey with 3.

    Returns the team score summed over the partner steps.
    """
    team = 0.0
    while (view := view_of(db, token)).stage in ("play", "survey"):
        with writing(db, token) as (session, ctx):
            if view.survey is not None:
                items = [SurveyAnswerIn(item=i.key, value=3) for i in view.survey.items]
                answers.submit_survey(session, ctx, view.survey.block, items)
                continue
            assert view.task is not None
            action = next(a.index for a in view.task.actions if a.available)
            team += flow.submit_step(session, ctx, view.task.open_step, action, 300.0).row.reward_team or 0.0
    return team


def finish(db: Database, token: str) -> None:
    """Answer the final questionnaire."""
    with writing(db, token) as (session, ctx):
        answers.submit_questionnaire(session, ctx, [QuestionnaireAnswerIn(item="hand", value="left")])
