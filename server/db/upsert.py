"""``INSERT ... ON CONFLICT`` for whichever database a session is bound to.

SQLAlchemy has the clause only in each dialect's own ``insert`` (SQLite and PostgreSQL spell it
alike); this is the one place that chooses between them, so the services and the API layer never
name a database.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session


def insert_on_conflict(session: Session, table: Any) -> postgresql.Insert | sqlite.Insert:
    """An insert into ``table`` that can take ``on_conflict_do_nothing`` or ``_do_update``."""
    name = session.get_bind().dialect.name
    if name == "postgresql":
        return postgresql.insert(table)
    if name == "sqlite":
        return sqlite.insert(table)
    raise ValueError(f"no INSERT ... ON CONFLICT for database {name!r}; use SQLite or PostgreSQL")
