"""A SQLite write returns only once its log is on the disk, flushed after the write lock passed on.

SQLite commits with ``synchronous=NORMAL`` and ``Database.write()`` calls ``fdatasync`` on the
log itself (``server/db/engine.py``). The flush is observed by wrapping the real
``os.fdatasync``: which file it flushes, whether the write gate is free by then, and whether the
commit is already there for another connection to read.
"""

import fcntl
import os
import sqlite3
from collections.abc import Iterator
from contextlib import closing, contextmanager
from pathlib import Path

import pytest
from sqlalchemy import update

from server.db.base import utc_now
from server.db.engine import Database, create_db_engine, sync_wal, wal_file
from server.db.migrate import upgrade
from server.db.models import ExperimenterCredential
from server.db.prepared import Write
from server.services.experimenter import set_token


def _gate_is_free(lock_file: Path) -> bool:
    probe = os.open(lock_file, os.O_RDONLY)
    try:
        fcntl.flock(probe, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    finally:
        os.close(probe)
    return True


@contextmanager
def _migrated(path: Path) -> Iterator[Database]:
    """The server's database over the SQLite file ``path``, migrated first."""
    url = f"sqlite:///{path}"
    upgrade(url)
    database = Database(create_db_engine(url))
    try:
        yield database
    finally:
        database.dispose()


@pytest.fixture
def flushes(monkeypatch):
    """Every ``fdatasync`` made, as (the file's path, what ``observe`` saw then); the real flush runs."""
    seen: list[tuple[str, object]] = []
    real = os.fdatasync
    observe: list = [lambda: None]

    def spy(fd: int) -> None:
        seen.append((os.readlink(f"/proc/self/fd/{fd}"), observe[0]()))
        real(fd)

    monkeypatch.setattr(os, "fdatasync", spy)
    return seen, observe


@pytest.mark.skipif(not Path("/proc/self/fd").exists(), reason="reads file names from /proc")
def test_a_write_flushes_its_log_once_after_the_gate_is_free_and_before_it_returns(tmp_path, flushes):
    path = tmp_path / "icpl.sqlite3"
    seen, observe = flushes

    def tokens_readable_elsewhere() -> int:
        with closing(sqlite3.connect(path)) as other:
            return int(other.execute("SELECT count(*) FROM experimenter_credentials").fetchone()[0])

    with _migrated(path) as database:
        seen.clear()
        lock = tmp_path / "icpl.sqlite3.write-lock"
        observe[0] = lambda: (_gate_is_free(lock), tokens_readable_elsewhere())
        with database.write() as session:
            set_token(session, "a-token-of-the-experimenter")
            assert seen == []  # nothing is flushed inside the transaction
        assert seen == [(str(path) + "-wal", (True, 1))]
        with pytest.raises(RuntimeError), database.write() as session:
            set_token(session, "another-token")
            raise RuntimeError("the block fails")
        assert len(seen) == 1  # rolled back: nothing to flush
        assert tokens_readable_elsewhere() == 1


@pytest.mark.skipif(not Path("/proc/self/fd").exists(), reason="reads file names from /proc")
def test_prepared_writes_flush_the_log_after_the_gate_is_free_and_only_when_kept(tmp_path, flushes):
    path = tmp_path / "icpl.sqlite3"
    seen, observe = flushes
    with _migrated(path) as database:
        observe[0] = lambda: _gate_is_free(tmp_path / "icpl.sqlite3.write-lock")
        with database.write() as session:
            set_token(session, "a-token-of-the-experimenter")
        seen.clear()
        touch = update(ExperimenterCredential).values(created_at=utc_now())
        assert database.write_rows([Write(touch, {})])
        assert seen == [(str(path) + "-wal", True)]
        assert not database.write_rows([Write(touch.where(ExperimenterCredential.id == -1), {})])
        assert len(seen) == 1  # rolled back: nothing to flush


def test_migrations_end_with_their_log_flushed_while_another_connection_keeps_it(tmp_path, flushes):
    # Alone, the migration's last connection checkpoints the log into the database file (SQLite
    # syncs that) and removes it; with a server's connection open the log stays and must be flushed.
    path = tmp_path / "icpl.sqlite3"
    seen, _ = flushes
    with closing(sqlite3.connect(path)) as server:
        server.execute("PRAGMA journal_mode=WAL")
        server.execute("SELECT count(*) FROM sqlite_master").fetchall()  # it now holds the log open
        upgrade(f"sqlite:///{path}")
        assert Path(str(path) + "-wal").exists()
        assert seen[-1][0] == str(path) + "-wal"


@pytest.mark.skipif(not Path("/proc/self/fd").exists(), reason="reads file names from /proc")
def test_a_database_named_through_a_symlink_flushes_the_log_beside_the_real_file(tmp_path, flushes):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "icpl.sqlite3").symlink_to(real / "icpl.sqlite3")
    seen, _ = flushes
    with _migrated(tmp_path / "icpl.sqlite3") as database:
        with database.write() as session:
            set_token(session, "a-token-of-the-experimenter")
        assert seen[-1][0] == str(real / "icpl.sqlite3-wal")
        assert not (tmp_path / "icpl.sqlite3-wal").exists()


def test_only_a_sqlite_file_has_a_log_to_flush(tmp_path):
    assert wal_file(f"sqlite:///{tmp_path / 'x.sqlite3'}") == tmp_path / "x.sqlite3-wal"
    assert wal_file("sqlite://") is None
    assert wal_file("sqlite:///:memory:") is None
    assert wal_file("postgresql+psycopg://icpl@127.0.0.1:5432/icpl") is None
    sync_wal(tmp_path / "gone.sqlite3-wal")  # a log SQLite removed (checkpointed) needs no flush
    sync_wal(None)
