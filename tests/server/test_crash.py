"""SIGKILL the server in the middle of bot sessions, restart it, and lose nothing."""

import threading
import time

import pytest
from sqlalchemy import func, select

from server.bots.player import BotConfig, BotResult
from server.bots.runner import run_bots
from server.db.models import StepRecord
from tests.server.checks import check_bot_run
from tests.server.helpers import LiveServer, migrated_url, reading, write_study

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def _stored_steps(url: str) -> int:
    with reading(url) as session:
        query = select(func.count()).select_from(StepRecord).where(StepRecord.human_action.is_not(None))
        return int(session.execute(query).scalar_one())


def _wait_for_steps(url: str, at_least: int, bots: threading.Thread) -> None:
    deadline = time.monotonic() + 120
    while _stored_steps(url) < at_least and bots.is_alive() and time.monotonic() < deadline:
        time.sleep(0.05)


def test_a_killed_and_restarted_server_loses_no_step(tmp_path):
    url = migrated_url(tmp_path)
    server = LiveServer(url, write_study(tmp_path)).start()
    config = BotConfig(seed=21, run="crash", patience=120)
    results: list[BotResult] = []
    bots = threading.Thread(target=lambda: results.extend(run_bots(server.url, 8, 8, config)))
    bots.start()
    try:
        for kill_after in (40, 200):
            _wait_for_steps(url, kill_after, bots)
            assert bots.is_alive(), "the bots finished before the server could be killed"
            server.kill()
            killed_at = _stored_steps(url)
            server.start()
        bots.join(timeout=300)
        assert not bots.is_alive()
    finally:
        server.stop()
    assert len(results) == 8 and sum(r.retries for r in results) > 0
    assert killed_at < sum(r.steps for r in results)
    stored = check_bot_run(url, config)
    assert len(stored) == 8
    assert sum(len(rows) for s in stored for rows in s.steps.values()) == sum(r.steps for r in results)
