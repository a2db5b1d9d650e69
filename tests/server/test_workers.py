"""Two uvicorn workers over one database serve 20 concurrent bot participants without an error."""

from collections import Counter

import pytest

from server.bots.player import BotConfig
from server.bots.runner import run_bots
from tests.server.checks import check_bot_run
from tests.server.helpers import live_server

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def test_two_workers_serve_twenty_concurrent_bots(tmp_path, database_url):
    config = BotConfig(seed=31, run="workers")
    with live_server(tmp_path, workers=2, database_url=database_url) as server:
        results = run_bots(server.url, 20, 20, config)
    assert len(results) == 20
    assert sum(r.retries for r in results) == 0
    stored = check_bot_run(server.database_url, config)
    assert len(stored) == 20
    assert Counter(s.participant.square_row for s in stored) == Counter({0: 5, 1: 5, 2: 5, 3: 5})
