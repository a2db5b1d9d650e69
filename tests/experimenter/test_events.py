"""The participant's event endpoint: a small validated body, bounded per participant."""

from __future__ import annotations

import httpx
import pytest
from sqlalchemy import func, select

from server.db.models import ParticipantEvent
from server.services import events
from server.services.context import load_participant
from tests.experimenter.conftest import Study
from tests.server.helpers import database

pytestmark = pytest.mark.e2e


def test_only_known_kinds_from_known_participants_are_stored(study: Study):
    with httpx.Client(base_url=study.url, timeout=30) as http:
        path = f"/api/participants/{study.person}/events"
        assert http.post(path, json={"kind": "blur"}).json() == {"stored": True}
        for body in ({"kind": "keylog"}, {"kind": "blur", "extra": 1}, {}, {"kind": "x" * 5000}):
            response = http.post(path, json=body)
            assert response.status_code == 422 and len(response.text) < 400
        assert (
            http.post("/api/participants/" + "a" * 32 + "/events", json={"kind": "blur"}).status_code == 404
        )


class _UndoError(Exception):
    """Raised to roll the probe's transaction back."""


def test_a_participants_log_is_bounded(study: Study, monkeypatch: pytest.MonkeyPatch):
    stored: list[bool] = []
    with pytest.raises(_UndoError), database(study.server.database_url) as db, db.write() as session:
        participant = load_participant(session, study.person, for_update=True).participant
        browser = ParticipantEvent.kind != "stage"
        mine = ParticipantEvent.participant_id == participant.id
        before = session.execute(select(func.count()).where(mine, browser)).scalar_one()
        monkeypatch.setattr(events, "MAX_BROWSER_EVENTS", before + 2)
        stored = [events.log_browser_event(session, participant, "focus") for _ in range(4)]
        session.flush()
        assert session.execute(select(func.count()).where(mine, browser)).scalar_one() == before + 2
        raise _UndoError
    assert stored == [True, True, False, False]
