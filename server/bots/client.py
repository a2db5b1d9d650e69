"""A small JSON client that retries what is safe to retry: lost connections and 503s.

Every participant request of the API is idempotent (a repeat of what is stored answers as
before), so a bot whose reply was lost, or whose server was killed and restarted, simply
sends the same request again.
"""

from __future__ import annotations

import ssl
import time
from collections.abc import Callable
from functools import cache
from typing import Any

import httpx

Observer = Callable[[str, str, int, float], None]
"""Told of every answered request: the method, the path, the status and the seconds it took."""


@cache
def _tls() -> ssl.SSLContext:
    """One TLS context for every client: loading the CA store takes about 50 ms here, per client."""
    return ssl.create_default_context()


class BotError(RuntimeError):
    """The server answered a bot with an error it cannot recover from."""


class RetryingClient:
    """``get``/``post`` returning decoded JSON; transport errors and 503s are retried.

    Args:
        base_url: the server, e.g. ``http://127.0.0.1:8000``.
        patience: how many seconds one request may keep failing before giving up.
        observer: called after every answered request (the load benchmark records latencies).
    """

    def __init__(self, base_url: str, *, patience: float = 60.0, observer: Observer | None = None) -> None:
        self._http = httpx.Client(base_url=base_url, timeout=30.0, verify=_tls())
        self.patience = patience
        self.observer = observer
        self.retries = 0

    def close(self) -> None:
        """Close the connections."""
        self._http.close()

    def request(self, method: str, path: str, body: dict[str, Any] | None = None) -> Any:
        """Send until answered (within ``patience``); ``BotError`` for any other error status."""
        deadline = time.monotonic() + self.patience
        pause = 0.05
        while True:
            started = time.perf_counter()
            try:
                response = self._http.request(method, path, json=body)
            except httpx.TransportError as error:
                reason = type(error).__name__
            else:
                if self.observer is not None:
                    self.observer(method, path, response.status_code, time.perf_counter() - started)
                if response.status_code != 503:
                    if response.status_code >= 400:
                        detail = response.text[:200]
                        raise BotError(f"{method} {path} -> {response.status_code}: {detail}")
                    return response.json()
                reason = "503"
            if time.monotonic() > deadline:
                raise BotError(f"{method} {path}: still failing ({reason}) after {self.patience:.0f} s")
            self.retries += 1
            time.sleep(pause)
            pause = min(pause * 2, 1.0)

    def get(self, path: str) -> Any:
        """``GET path``."""
        return self.request("GET", path)

    def post(self, path: str, body: dict[str, Any] | None = None) -> Any:
        """``POST path`` with a JSON body."""
        return self.request("POST", path, body)
