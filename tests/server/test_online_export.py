"""The export and the dashboard's timing for an online study: device, looks per block,
comprehension attempts, endings and codes, bonus, and durations recomputed from the stage log."""

from __future__ import annotations

import json
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from sqlalchemy import select

from server.db.engine import Database
from server.db.models import Participant, ParticipantEvent
from server.definition.loader import LoadedStudy, load_study
from server.export.bundle import ExportOptions, build_bundle
from server.schemas import DeviceIn
from server.services import flow, screening
from server.services.context import writing
from server.services.timing import timing
from tests.server.helpers import database, write_study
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
)


@pytest.fixture
def study(tmp_path: Path) -> LoadedStudy:
    return load_study(write_study(tmp_path, ONLINE_STUDY))


@pytest.fixture
def db(database_url: str) -> Iterator[Database]:
    with database(database_url) as opened:
        yield opened


def _spread_stage_times(db: Database, public_id: str, seconds: float) -> list[float]:
    """Space the participant's stage changes ``seconds`` apart (as if a person took that long)."""
    with db.write() as session:
        p = session.execute(select(Participant).where(Participant.public_id == public_id)).scalar_one()
        events = session.execute(
            select(ParticipantEvent)
            .where(ParticipantEvent.participant_id == p.id, ParticipantEvent.kind == "stage")
            .order_by(ParticipantEvent.id)
        ).scalars()
        times = []
        for i, event in enumerate(events):
            event.created_at = p.created_at + timedelta(seconds=seconds * i)
            times.append(seconds * i)
        if p.completed_at is not None:
            p.completed_at = p.created_at + timedelta(seconds=times[-1])
    return times


def _rows(db: Database, study: LoadedStudy) -> dict[str, list[dict[str, object]]]:
    with db.read() as session:
        bundle = build_bundle(session, study, ExportOptions())
    return json.loads(bundle.files["export.json"])["tables"]


def test_a_completed_and_a_screened_out_participant_in_the_export(db, study):
    done = join(db, study, "DONE")
    with writing(db, done) as (session, ctx):
        screening.report_device(session, ctx, DeviceIn(**DESKTOP))
    through_training(db, done)
    attempt(db, done, 1, WRONG)
    attempt(db, done, 2, RIGHT)
    team = play_to_the_questionnaire(db, done)
    finish(db, done)
    out = join(db, study, "OUT")
    with writing(db, out) as (session, ctx):
        screening.report_device(
            session, ctx, DeviceIn(**{**DESKTOP, "touch_points": 5, "fine_pointer": False})
        )
    tables = _rows(db, study)
    people = {row["prolific_pid"]: row for row in tables["participants"]}
    first, second = people["DONE"], people["OUT"]
    assert (first["ending"], first["completion_code"], first["status"]) == ("completed", "DONE1", "completed")
    assert (second["ending"], second["completion_code"]) == ("screened_out_device", "DEVICE1")
    assert (second["device_touch_only"], second["device_passed"], second["last_part"]) == (1, 0, "consent")
    assert (first["device_viewport_width"], first["device_time_zone"], first["device_touch_only"]) == (
        1280,
        "Europe/London",
        0,
    )
    assert (
        first["comprehension_attempts"],
        first["comprehension_failures"],
        first["comprehension_passed"],
    ) == (
        2,
        1,
        1,
    )
    assert first["team_points"] == pytest.approx(team)
    assert first["bonus"] == round(min(1.5, 0.01 * max(0.0, team)), 2)
    check = [(r["attempt"], r["item"], r["choice"], r["correct"]) for r in tables["comprehension"]]
    assert check == [
        (1, "heavy", "moves", 0),
        (1, "goal", "team score", 1),
        (2, "heavy", "stays", 1),
        (2, "goal", "team score", 1),
    ]
    with db.read() as session:
        p = session.execute(select(Participant).where(Participant.prolific_pid == "DONE")).scalar_one()
        looks = [study.definition.looks[i].name for i in p.partner_looks or []]
        order = list(p.partner_order)
    assert [first[f"{key}_look"] for key in order] == looks
    partner_steps = [row for row in tables["steps"] if row["participant"] == first["participant"]]
    by_block = {row["partner"]: row["look"] for row in partner_steps if row["block_kind"] == "partner"}
    assert [by_block[key] for key in order] == looks
    assert {row["look"] for row in partner_steps if row["block_kind"] == "training"} == {None}


def test_durations_are_the_gaps_between_stage_changes(db, study):
    token = join(db, study, "TIMED")
    through_training(db, token)
    attempt(db, token, 1, RIGHT)
    play_to_the_questionnaire(db, token)
    finish(db, token)
    tables = _rows(db, study)
    public_id = tables["participants"][0]["participant"]
    assert isinstance(public_id, str)
    times = _spread_stage_times(db, public_id, 10.0)
    row = _rows(db, study)["participants"][0]
    # join, instructions, training x2, comprehension, (play, survey) x 4, questionnaire, complete
    assert len(times) == 15
    assert (row["seconds_consent"], row["seconds_instructions"], row["seconds_training"]) == (
        10.0,
        10.0,
        20.0,
    )
    assert (row["seconds_comprehension"], row["seconds_play"], row["seconds_survey"]) == (10.0, 40.0, 40.0)
    assert (row["seconds_questionnaire"], row["seconds_session"]) == (10.0, 140.0)
    keys = [p.key for p in study.definition.partners]
    assert {row[f"{key}_seconds_play"] for key in keys} == {10.0}
    with db.read() as session:
        view = timing(session, study, None)
    parts = {(p.part, p.position): p for p in view.parts}
    assert (view.participants, view.completed, view.session.median_s) == (1, 1, 140.0)
    assert parts[("training", None)].median_s == 20.0 and parts[("play", 2)].finished == 1
    assert view.estimated_minutes == 12 and view.time_limit_minutes == 30


def test_the_dashboard_counts_drop_out_where_it_happened(db, study):
    quit_early = join(db, study, "Q1")
    through_training(db, quit_early)
    declined = join(db, study, "Q2")
    with writing(db, declined) as (session, ctx):
        flow.consent(session, ctx, False)
    join(db, study, "BOT", bot=True)
    with db.write() as session:
        p = session.execute(select(Participant).where(Participant.prolific_pid == "Q1")).scalar_one()
        p.active_at = p.created_at - timedelta(hours=3)
    with db.read() as session:
        view = timing(session, study, None)
    parts = {(p.part, p.position): p for p in view.parts}
    assert view.participants == 2
    assert (parts[("comprehension", None)].abandoned, parts[("comprehension", None)].reached) == (1, 1)
    assert (parts[("consent", None)].ended, parts[("consent", None)].reached) == (1, 2)
    assert parts[("play", 1)].reached == 0
