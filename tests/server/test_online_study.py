"""What an online study adds to the flow, on SQLite and PostgreSQL: looks, guided training, the
comprehension check, the device rule, the endings with their codes, the time limit and the bonus.

The flow functions run in-process over a real migrated database (``server.api.deps`` transactions,
as the routes use them); the request bodies are checked over HTTP against a live server.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import httpx
import pytest
from sqlalchemy import select, update

from server.db.engine import Database
from server.db.models import ComprehensionAttempt, DeviceReport, Participant
from server.definition.loader import LoadedStudy, load_study
from server.schemas import DeviceIn
from server.services import flow, screening
from server.services.context import reading, writing
from server.services.errors import ConflictError, InvalidInputError
from tests.server.helpers import LiveServer, database, live_server, write_study
from tests.server.online import (
    DESKTOP,
    ONLINE_STUDY,
    RIGHT,
    WRONG,
    attempt,
    finish,
    join,
    play_to_the_questionnaire,
    through_training,
    view_of,
)


@pytest.fixture
def study(tmp_path: Path) -> LoadedStudy:
    return load_study(write_study(tmp_path, ONLINE_STUDY))


@pytest.fixture
def db(database_url: str) -> Iterator[Database]:
    with database(database_url) as opened:
        yield opened


def test_consent_text_names_the_timing_and_the_bonus(db, study):
    view = view_of(db, join(db, study))
    assert view.text is not None and view.text.startswith("About 12 minutes. You earn a bonus of £0.01")
    assert view.device is not None and (view.device.min_width, view.device.allow_touch_only) == (800, False)


def test_looks_are_crossed_with_the_partner_order(db, study):
    tokens = [join(db, study, f"P{i}") for i in range(16)]
    join(db, study, "BOT", bot=True)
    with db.read() as session:
        people = session.execute(select(Participant).where(Participant.kind == "real")).scalars().all()
        pairs = Counter()
        first_look = Counter()
        for p in people:
            assert p.partner_looks is not None and sorted(p.partner_looks) == [0, 1, 2, 3]
            pairs.update(zip(p.partner_order, p.partner_looks, strict=True))
            first_look[(p.square_row, p.partner_looks[0])] += 1
    assert len(tokens) == len(people) == 16
    # every partner met every look exactly as often (4 order rows x 4 look rows)
    assert set(pairs.values()) == {4} and len(pairs) == 16
    # within each partner order, the first partner wore each look once: the look says nothing of the row
    assert set(first_look.values()) == {1} and len(first_look) == 16
    view = view_of(db, tokens[0])
    names = [look.name for look in study.definition.looks]
    with reading(db, tokens[0]) as (_, ctx):
        partner_plans = [plan for plan in ctx.plans if plan.kind == "partner"]
    assert [plan.label for plan in partner_plans] == [names[i] for i in ctx.participant.partner_looks or []]
    assert view.stage == "consent"


def test_a_training_step_accepts_only_its_guided_action(db, study):
    token = join(db, study)
    with writing(db, token) as (session, ctx):
        flow.consent(session, ctx, True)
    with writing(db, token) as (session, ctx):
        flow.finish_instructions(session, ctx)
    task = view_of(db, token).task
    assert task is not None and task.guide is not None and task.guide.prompt == "Clear a light object."
    other = len(task.object_types)  # the no-op: available, but not this step's
    with (
        pytest.raises(InvalidInputError, match="this training step asks for action 2"),
        writing(db, token) as (session, ctx),
    ):
        flow.submit_step(session, ctx, task.open_step, other, 100.0)
    assert view_of(db, token).task == task


def test_the_comprehension_check_explains_retries_and_screens_out(db, study):
    token = join(db, study)
    through_training(db, token)
    view = view_of(db, token)
    assert view.stage == "comprehension" and view.comprehension is not None
    assert view.comprehension.attempt == 1 and view.comprehension.feedback == []
    assert not hasattr(view.comprehension.items[0], "answer")
    view = attempt(db, token, 1, WRONG)
    check = view.comprehension
    assert view.stage == "comprehension" and check is not None and (check.attempt, check.failures) == (2, 1)
    assert [(f.key, f.correct, f.explanation) for f in check.feedback] == [
        ("heavy", False, "Heavy boxes need both arms."),
        ("goal", True, None),
    ]
    assert check.last_answers == WRONG
    assert attempt(db, token, 1, WRONG) == view  # a repeat answers as before
    with pytest.raises(ConflictError, match="attempt 1 was already stored"):
        attempt(db, token, 1, RIGHT)
    with pytest.raises(ConflictError, match="the next attempt is 2"):
        attempt(db, token, 3, RIGHT)
    with pytest.raises(InvalidInputError, match="not one of its choices"):
        attempt(db, token, 2, {"heavy": "flies", "goal": "team score"})
    with pytest.raises(InvalidInputError, match="every comprehension item"):
        attempt(db, token, 2, {"heavy": "stays"})
    view = attempt(db, token, 2, WRONG)
    assert view.stage == "screened_out" and view.completion is not None
    assert (view.completion.ending, view.completion.code) == ("screened_out_comprehension", "CHECK1")
    assert view.completion.redirect_url == "https://app.prolific.com/submissions/complete?cc=CHECK1"
    with db.read() as session:
        stored = session.execute(
            select(ComprehensionAttempt).order_by(ComprehensionAttempt.attempt)
        ).scalars()
        assert [(a.attempt, a.passed, a.wrong) for a in stored] == [
            (1, False, ["heavy"]),
            (2, False, ["heavy"]),
        ]


def test_passing_the_check_opens_the_first_partner(db, study):
    token = join(db, study)
    through_training(db, token)
    attempt(db, token, 1, WRONG)
    view = attempt(db, token, 2, RIGHT)
    assert view.stage == "play" and view.task is not None and view.task.kind == "partner"
    assert view.progress.partner == 1


def test_a_device_that_fails_the_rule_before_consent_is_screened_out(db, study):
    token = join(db, study)
    small = DeviceIn(**{**DESKTOP, "viewport_width": 390, "viewport_height": 700})
    with writing(db, token) as (session, ctx):
        screening.report_device(session, ctx, DeviceIn(**DESKTOP))
    assert view_of(db, token).stage == "consent"
    with writing(db, token) as (session, ctx):
        screening.report_device(session, ctx, small)
    view = view_of(db, token)
    assert view.stage == "screened_out" and view.completion is not None
    assert (view.completion.ending, view.completion.code) == ("screened_out_device", "DEVICE1")
    with db.read() as session:
        report = session.execute(select(DeviceReport)).scalar_one()
        assert (report.viewport_width, report.passed, report.time_zone) == (390, False, "Europe/London")


def test_a_touch_only_device_is_screened_out_and_a_report_after_consent_changes_nothing(db, study):
    phone = DeviceIn(**{**DESKTOP, "touch_points": 5, "fine_pointer": False})
    assert screening.touch_only(phone) and not screening.device_passes(study.definition.device, phone)
    token = join(db, study)
    with writing(db, token) as (session, ctx):
        screening.report_device(session, ctx, DeviceIn(**DESKTOP))
    with writing(db, token) as (session, ctx):
        flow.consent(session, ctx, True)
    with writing(db, token) as (session, ctx):
        screening.report_device(session, ctx, phone)
    assert view_of(db, token).stage == "instructions"
    with db.read() as session:
        assert session.execute(select(DeviceReport.touch_points)).scalar_one() == 0


def test_declining_gives_the_declined_code(db, study):
    token = join(db, study)
    with writing(db, token) as (session, ctx):
        flow.consent(session, ctx, False)
    completion = view_of(db, token).completion
    assert completion is not None and (completion.ending, completion.code) == ("declined", "NOCONSENT1")
    assert completion.redirect_url == "https://app.prolific.com/submissions/complete?cc=NOCONSENT1"


def test_a_session_past_its_time_limit_ends_at_the_next_block(db, study):
    token = join(db, study)
    through_training(db, token)
    with db.write() as session:
        joined = session.execute(select(Participant.created_at)).scalar_one()
        session.execute(update(Participant).values(created_at=joined - timedelta(minutes=31)))
    view = attempt(db, token, 1, RIGHT)
    assert view.stage == "timed_out" and view.completion is not None
    assert (view.completion.ending, view.completion.code) == ("timed_out", "TIME1")


def test_the_completion_page_gives_the_bonus_earned_with_the_partners(db, study):
    token = join(db, study)
    through_training(db, token)
    attempt(db, token, 1, RIGHT)
    team = play_to_the_questionnaire(db, token)
    assert view_of(db, token).stage == "questionnaire"
    finish(db, token)
    completion = view_of(db, token).completion
    assert completion is not None and (completion.ending, completion.code) == ("completed", "DONE1")
    amount = min(1.5, 0.01 * max(0.0, team))
    assert completion.bonus == f"£{amount:.2f} (team score {team:g})"


@pytest.fixture(scope="module")
def online(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    folder = Path(tmp_path_factory.mktemp("online"))
    with live_server(folder, ONLINE_STUDY) as running:
        yield running


@pytest.mark.e2e
def test_the_device_and_comprehension_bodies_are_checked(online: LiveServer):
    with httpx.Client(base_url=online.url, timeout=30) as client:
        token = client.post("/api/participants", json={}).json()["token"]
        base = f"/api/participants/{token}"
        for bad in (
            {**DESKTOP, "user_agent": "x\u0000y"},
            {**DESKTOP, "viewport_width": -1},
            {**DESKTOP, "pixel_ratio": "2"},
            {**DESKTOP, "time_zone": "Europe/<b>"},
            {k: v for k, v in DESKTOP.items() if k != "fine_pointer"},
            {**DESKTOP, "extra": 1},
        ):
            assert client.post(f"{base}/device", json=bad).status_code == 422
        assert client.post(f"{base}/device", json=DESKTOP).json()["stage"] == "consent"
        for bad_check in (
            {"attempt": 0, "answers": [{"item": "heavy", "choice": "stays"}]},
            {"attempt": 1, "answers": []},
            {"attempt": 1, "answers": [{"item": "heavy", "choice": ""}]},
        ):
            assert client.post(f"{base}/comprehension", json=bad_check).status_code == 422
        answer = client.post(
            f"{base}/comprehension", json={"attempt": 1, "answers": [{"item": "heavy", "choice": "stays"}]}
        )
        assert answer.status_code == 409 and "not open" in answer.json()["detail"]
