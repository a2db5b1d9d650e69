"""A database too busy to give a connection in time is a 503 to retry, never a 500."""

import asyncio
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
from fastapi import FastAPI
from sqlalchemy import create_engine, text

from server.api import errors


def test_a_pool_timeout_is_a_503_the_bots_retry(tmp_path: Path):
    engine = create_engine(
        f"sqlite:///{tmp_path / 'db.sqlite3'}", pool_size=1, max_overflow=0, pool_timeout=0.1
    )
    app = FastAPI()
    errors.install(app)

    @app.get("/query")
    def query() -> dict[str, int]:
        with engine.connect() as connection:
            return {"one": connection.execute(text("SELECT 1")).scalar_one()}

    async def two_requests() -> tuple[httpx.Response, httpx.Response]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://127.0.0.1") as client:
            free = await client.get("/query")
            with engine.connect():
                busy = await client.get("/query")
        return free, busy

    try:
        with ThreadPoolExecutor(max_workers=1) as thread:  # its own event loop, whatever runs in this one
            free, busy = thread.submit(asyncio.run, two_requests()).result(timeout=60)
    finally:
        engine.dispose()
    assert free.json() == {"one": 1}
    assert busy.status_code == 503 and busy.json() == {"detail": "the database is busy; retry"}
