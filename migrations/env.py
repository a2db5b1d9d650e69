"""Alembic environment: our engine (with the SQLite recipe) and batch mode for SQLite."""

from __future__ import annotations

from alembic import context

from server.db import models
from server.db.engine import create_db_engine
from server.settings import Settings

config = context.config
metadata = models.Base.metadata
"""Every table, registered by importing ``server.db.models`` (``Base`` alone has none)."""
url = config.get_main_option("sqlalchemy.url") or Settings().database_url


def run_offline() -> None:
    """Emit SQL without a database connection."""
    context.configure(url=url, target_metadata=metadata, literal_binds=True, render_as_batch=True)
    with context.begin_transaction():
        context.run_migrations()


def run_online() -> None:
    """Run the migrations on a connection in one transaction."""
    engine = create_db_engine(url)
    try:
        with engine.connect() as connection:
            context.configure(
                connection=connection, target_metadata=metadata, render_as_batch=True, compare_type=True
            )
            with context.begin_transaction():
                context.run_migrations()
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_offline()
else:
    run_online()
