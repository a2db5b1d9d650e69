"""The experimenter's credential: generated once by default, or chosen in settings."""

from pathlib import Path

import pytest

from server.commands.serve import prepare
from server.db.engine import Database, create_db_engine
from server.services.errors import UnauthorizedError
from server.services.experimenter import check_token
from server.settings import Settings


def _check(url: str, token: str | None) -> None:
    database = Database(create_db_engine(url))
    try:
        with database.write() as session:
            check_token(session, token)
    finally:
        database.dispose()


def test_a_generated_token_is_printed_once_and_then_kept(tmp_path: Path):
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'a.sqlite3'}")
    token = prepare(settings)
    assert token is not None and len(token) >= 24
    assert prepare(settings) is None
    _check(settings.database_url, token)
    with pytest.raises(UnauthorizedError, match="wrong experimenter token"):
        _check(settings.database_url, token + "x")


def test_a_token_from_settings_replaces_the_generated_one(tmp_path: Path):
    url = f"sqlite:///{tmp_path / 'b.sqlite3'}"
    generated = prepare(Settings(database_url=url))
    assert generated is not None
    chosen = "a-long-chosen-experimenter-secret"
    assert prepare(Settings(database_url=url, experimenter_token=chosen)) is None
    _check(url, chosen)
    with pytest.raises(UnauthorizedError):
        _check(url, generated)


def test_a_short_configured_token_is_refused():
    with pytest.raises(ValueError, match="experimenter_token"):
        Settings(experimenter_token="short")
