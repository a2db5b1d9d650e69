"""Limits on what one client may send: a body size, and rates of joins and of failed logins.

The body limit (FastAPI has none) answers 413 before any handler runs. The rates are counted
by the ``limits`` library's fixed-window strategy over ``DatabaseCounters``, a storage in the
study's own database (table ``rate_counters``), so every worker process counts the same hits:
with the library's in-memory storage each of N workers would keep its own count, and since
the kernel spreads a client's connections over the workers (``server.workers``), a client
would get up to N times the limit. A fixed window lets a client spend a whole window's
allowance at its end and the next one's at the start of the next (twice the limit in a short
burst); the hourly limit bounds what that gains.
"""

from __future__ import annotations

import json
import logging
import math
import time

from limits import RateLimitItem, parse_many
from limits.storage import Storage
from limits.strategies import FixedWindowRateLimiter
from sqlalchemy import delete, select
from sqlalchemy.exc import SQLAlchemyError
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.db.engine import Database
from server.db.models import RateCounter
from server.db.upsert import insert_on_conflict
from server.services.errors import RateLimitedError

log = logging.getLogger("icpl.security")


class BodyLimit:
    """Pure ASGI middleware: buffer at most ``max_bytes`` of a request body, else answer 413."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def _reject(self, send: Send) -> None:
        body = json.dumps({"detail": f"request body larger than {self.max_bytes} bytes"}).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        await send({"type": "http.response.start", "status": 413, "headers": headers})
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Pass the request on with its body buffered, or answer 413."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope["headers"]:
            if name == b"content-length" and (not value.isdigit() or int(value) > self.max_bytes):
                await self._reject(send)
                return
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] != "http.request":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await self._reject(send)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if replayed:
                return await receive()
            replayed = True
            return {"type": "http.request", "body": b"".join(chunks), "more_body": False}

        await self.app(scope, replay, send)


class DatabaseCounters(Storage):
    """A ``limits`` storage whose counters are rows of ``rate_counters`` (every worker sees them).

    Each hit is one short write transaction that first deletes the expired counters (so the
    table holds only live windows, one row per limit and client address) and then adds the hit
    to the key's counter, creating it with its window's end when there is none.
    """

    def __init__(self, db: Database) -> None:
        super().__init__()
        self.db = db

    @property
    def base_exceptions(self) -> type[Exception]:
        """What the database raises."""
        return SQLAlchemyError

    def incr(self, key: str, expiry: int, amount: int = 1) -> int:
        """Add ``amount`` hits to ``key``'s counter (a new window of ``expiry`` s if none is live)."""
        now = time.time()
        with self.db.write() as session:
            session.execute(delete(RateCounter).where(RateCounter.expires_at <= now))
            statement = insert_on_conflict(session, RateCounter).values(
                key=key, hits=amount, expires_at=now + expiry
            )
            upsert = statement.on_conflict_do_update(
                index_elements=[RateCounter.key], set_={"hits": RateCounter.hits + amount}
            ).returning(RateCounter.hits)
            return int(session.execute(upsert).scalar_one())

    def _live(self, key: str) -> RateCounter | None:
        with self.db.read() as session:
            query = select(RateCounter).where(RateCounter.key == key, RateCounter.expires_at > time.time())
            counter = session.execute(query).scalar_one_or_none()
            if counter is not None:
                session.expunge(counter)
            return counter

    def get(self, key: str) -> int:
        """The hits in ``key``'s live window (0 when none is live)."""
        counter = self._live(key)
        return 0 if counter is None else counter.hits

    def get_expiry(self, key: str) -> float:
        """When ``key``'s live window ends (now when none is live)."""
        counter = self._live(key)
        return time.time() if counter is None else counter.expires_at

    def check(self) -> bool:
        """The database answers."""
        with self.db.read() as session:
            session.connection()
        return True

    def reset(self) -> int | None:
        """Forget every counter."""
        with self.db.write() as session:
            session.execute(delete(RateCounter))
        return None

    def clear(self, key: str) -> None:
        """Forget ``key``'s counter."""
        with self.db.write() as session:
            session.execute(delete(RateCounter).where(RateCounter.key == key))


class RateLimits:
    """The study server's two rate limits, per client address: joins, and failed experimenter logins.

    Args:
        db: where the counters live.
        joins: the join limit as the ``limits`` library writes it (``ICPL_JOIN_RATE_LIMIT``).
        auth_failures: the failed-login limit (``ICPL_AUTH_FAILURE_LIMIT``).
    """

    def __init__(self, db: Database, *, joins: str, auth_failures: str) -> None:
        self._limiter = FixedWindowRateLimiter(DatabaseCounters(db))
        self._joins = parse_many(joins)
        self._failures = parse_many(auth_failures)

    def _retry_after(self, item: RateLimitItem, *key: str) -> int:
        reset = self._limiter.get_window_stats(item, *key).reset_time
        return max(1, math.ceil(reset - time.time()))

    def join(self, address: str) -> None:
        """Count a join from ``address``; ``RateLimitedError`` once it exceeds the join limit."""
        for item in self._joins:
            if not self._limiter.hit(item, "join", address):
                log.warning("join rate limit %s reached by %s", item, address)
                raise RateLimitedError(
                    "too many joins from your address; wait a little",
                    self._retry_after(item, "join", address),
                )

    def check_login(self, address: str) -> None:
        """``RateLimitedError`` while ``address`` is over the failed-login limit (nothing is counted)."""
        for item in self._failures:
            if not self._limiter.test(item, "login", address):
                raise RateLimitedError(
                    "too many failed logins from your address; wait",
                    self._retry_after(item, "login", address),
                )

    def failed_login(self, address: str, reason: str) -> None:
        """Count and log (warning) a failed experimenter authentication from ``address``."""
        log.warning("experimenter authentication failed from %s: %s", address, reason)
        for item in self._failures:
            self._limiter.hit(item, "login", address)
