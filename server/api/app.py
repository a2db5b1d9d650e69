"""The application factory.

Nothing is created at import: ``create_app()`` returns an app whose
lifespan loads the study, opens the database (refusing one whose migrations are behind) and
closes it at shutdown. ``uvicorn --factory server.api.app:create_app`` runs it.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from server.api import errors
from server.api.deps import ParticipantTurns
from server.api.limits import BodyLimit
from server.api.routes import experimenter, pages, participants
from server.db.engine import Database, create_db_engine
from server.db.migrate import current_revision, head_revision
from server.definition.loader import load_study
from server.settings import Settings


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the study server from ``settings`` (read from the environment when omitted)."""
    settings = settings or Settings()
    static_dir = settings.static_dir if settings.static_dir.is_dir() else None

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.study = load_study(settings.study_file)
        revision, head = current_revision(settings.database_url), head_revision()
        if revision != head:
            raise RuntimeError(f"the database is at migration {revision}, not {head}: run `icpl db upgrade`")
        timeout_ms = settings.sqlite_busy_timeout_ms
        engine = create_db_engine(settings.database_url, busy_timeout_ms=timeout_ms)
        app.state.db = Database(engine, lock_timeout_s=timeout_ms / 1000)
        app.state.turns = ParticipantTurns()
        try:
            yield
        finally:
            app.state.db.dispose()

    app = FastAPI(title="ICPL study server", version="1", lifespan=lifespan)
    app.state.settings = settings
    app.state.static_dir = static_dir
    errors.install(app)
    app.include_router(participants.router)
    app.include_router(pages.router)
    app.include_router(experimenter.router)
    app.include_router(experimenter.pages)
    if static_dir is not None:
        app.mount("/static", StaticFiles(directory=static_dir), name="static")
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    return app
