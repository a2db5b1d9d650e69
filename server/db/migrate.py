"""Alembic, driven from code: ``icpl db upgrade`` and ``icpl serve`` both call ``upgrade``.

The migration scripts live in the top-level ``migrations/`` folder of the source tree (the
project is installed editable, as ``make`` does).
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory

from server.db.engine import create_db_engine, sync_wal, wal_file

MIGRATIONS = Path(__file__).resolve().parents[2] / "migrations"


def alembic_config(database_url: str) -> Config:
    """An Alembic configuration for ``database_url`` over our migration scripts."""
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    config.set_main_option("sqlalchemy.url", database_url.replace("%", "%%"))
    return config


def upgrade(database_url: str, revision: str = "head") -> None:
    """Apply the migrations up to ``revision``; on disk when this returns."""
    command.upgrade(alembic_config(database_url), revision)
    sync_wal(wal_file(database_url))


def downgrade(database_url: str, revision: str) -> None:
    """Revert the migrations down to ``revision`` (``base``: an empty schema); on disk when this returns."""
    command.downgrade(alembic_config(database_url), revision)
    sync_wal(wal_file(database_url))


def current_revision(database_url: str) -> str | None:
    """The revision the database is at (``None`` before the first migration)."""
    engine = create_db_engine(database_url)
    try:
        with engine.connect() as connection:
            return MigrationContext.configure(connection).get_current_revision()
    finally:
        engine.dispose()


def head_revision() -> str | None:
    """The newest revision among the migration scripts."""
    return ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()
