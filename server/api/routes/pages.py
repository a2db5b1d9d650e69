"""Links people open in a browser: the join link, the participant page, and a health check."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response

from server.api.deps import CurrentStudy, Db, Token
from server.api.errors import responses
from server.schemas import Health, JoinIn
from server.services import flow

router = APIRouter(tags=["pages"])

Recruitment = Annotated[str | None, Query(max_length=64, pattern=r"^[A-Za-z0-9_.:-]+$")]

_PLACEHOLDER = """<!doctype html><meta charset="utf-8"><title>ICPL study</title>
<p>The study page is not installed on this server (no <code>static/</code> folder).
The participant's state is at <code>/api/participants/&lt;token&gt;</code>; see <a href="/docs">/docs</a>.</p>
"""


@router.get("/join", status_code=303, response_class=RedirectResponse, responses=responses(413, 422, 503))
def join_link(
    study: CurrentStudy,
    db: Db,
    PROLIFIC_PID: Recruitment = None,
    STUDY_ID: Recruitment = None,
    SESSION_ID: Recruitment = None,
) -> RedirectResponse:
    """The participant link: joins the study and redirects to the participant's own page."""
    request = JoinIn(prolific_pid=PROLIFIC_PID, study_id=STUDY_ID, session_id=SESSION_ID)
    with db.write() as session:
        token = flow.join(session, study, request).token
    return RedirectResponse(f"/p/{token}", status_code=303)


HTML = {"text/html": {"schema": {"type": "string"}}}
PAGE: dict[int | str, dict[str, object]] = {200: {"description": "The participant page", "content": HTML}}
"""The page is HTML and its errors JSON (``response_class=HTMLResponse`` would document both as HTML)."""


@router.get("/p/{token}", response_model=None, responses={**PAGE, **responses(422)})
def participant_page(token: Token, request: Request) -> Response:
    """The participant's page (the browser UI reads its token from the address)."""
    index = request.app.state.static_dir / "index.html" if request.app.state.static_dir else None
    if index is not None and index.is_file():
        return FileResponse(index)
    return HTMLResponse(_PLACEHOLDER)


@router.get("/api/health", response_model=Health, responses=responses(503))
def health(study: CurrentStudy, db: Db) -> Health:
    """The server answers and its database is reachable."""
    with db.read() as session:
        session.connection()
    return Health(status="ok", study=study.hash)
