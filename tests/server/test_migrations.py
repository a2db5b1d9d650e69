from datetime import datetime, timedelta, timezone
from pathlib import Path

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect, select

from server.db.engine import create_db_engine
from server.db.migrate import current_revision, downgrade, head_revision, upgrade
from server.db.models import Base, StudyVersion
from tests.server.helpers import database, migrated_url


def test_the_models_and_the_migrations_agree(database_url: str):
    url = database_url
    engine = create_db_engine(url)
    try:
        with engine.connect() as connection:
            context = MigrationContext.configure(connection, opts={"compare_type": True})
            assert compare_metadata(context, Base.metadata) == []
    finally:
        engine.dispose()
    assert current_revision(url) == head_revision()


def test_the_migrations_revert_and_reapply(database_url: str):
    url = database_url
    downgrade(url, "base")
    engine = create_db_engine(url)
    try:
        assert set(inspect(engine).get_table_names()) == {"alembic_version"}
        upgrade(url)
        assert set(Base.metadata.tables) <= set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


def test_sqlite_runs_with_wal_normal_sync_and_foreign_keys(tmp_path: Path):
    # NORMAL: ``Database.write()`` flushes the log after each commit itself (tests/server/test_durability.py).
    engine = create_db_engine(migrated_url(tmp_path))
    try:
        with engine.connect() as connection:
            pragma = {
                name: connection.exec_driver_sql(f"PRAGMA {name}").scalar()
                for name in ("journal_mode", "synchronous", "foreign_keys")
            }
    finally:
        engine.dispose()
    assert pragma == {"journal_mode": "wal", "synchronous": 1, "foreign_keys": 1}


def test_timestamps_read_back_aware_in_utc(database_url: str):
    written = datetime(2026, 1, 1, 12, 30, tzinfo=timezone(timedelta(hours=2)))
    with database(database_url) as db:
        with db.write() as session:
            session.add(StudyVersion(hash="0" * 64, name="n", version="1", source="", created_at=written))
        with db.read() as session:
            stored = session.execute(select(StudyVersion.created_at)).scalar_one()
    assert stored == written and stored.tzinfo is not None and stored.utcoffset() == timedelta(0)
