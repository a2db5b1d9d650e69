"""A small JSON client that retries what is safe to retry: lost connections and 503s.

Every participant request of the API is idempotent (a repeat of what is stored answers as
before), so a bot whose reply was lost, or whose server was killed and restarted, simply
sends the same request again. Each client keeps one HTTP/1.1 connection alive
(``Connection``): a plain socket (TLS-wrapped for ``https``) whose answers are parsed by
``httptools``, the parser uvicorn serves with. The load generator shares the cores with the
server it measures, and the standard library's ``http.client`` spent a good part of a bot's CPU
parsing answer headers through the ``email`` package (benchmarks/results/bot_client.md).
"""

from __future__ import annotations

import json
import socket
import ssl
import time
from collections.abc import Callable
from functools import cache
from typing import Any
from urllib.parse import urlsplit

import httptools

Observer = Callable[[str, str, int, float], None]
"""Told of every answered request: the method, the path, the status and the seconds it took."""


class BotError(RuntimeError):
    """The server answered a bot with an error it cannot recover from."""


class ProtocolError(ConnectionError):
    """The server's answer was not well-formed HTTP/1.1 (the connection is dropped)."""


TransportError = (OSError,)
"""What a lost, refused or broken connection raises (timeouts and ``ProtocolError`` are ``OSError`` too)."""


@cache
def _tls_context() -> ssl.SSLContext:
    # One context for every connection: loading the CA store costs tens of milliseconds.
    return ssl.create_default_context()


class Connection:
    """One kept-alive HTTP/1.1 connection: ``exchange`` sends a request and reads its whole answer.

    Args:
        host, port: the server.
        https: wrap the socket in TLS, checking the server's certificate for ``host``.
        timeout: seconds any one send or receive may wait (``TimeoutError``, an ``OSError``).
    """

    def __init__(self, host: str, port: int, *, https: bool = False, timeout: float = 30.0) -> None:
        sock = socket.create_connection((host, port), timeout=timeout)
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._socket = _tls_context().wrap_socket(sock, server_hostname=host) if https else sock
        except BaseException:
            sock.close()
            raise
        self._host = (f"[{host}]:{port}" if ":" in host else f"{host}:{port}").encode(
            "ascii"
        )  # an IPv6 literal in []
        self._parser = httptools.HttpResponseParser(self)
        self._body: list[bytes] = []
        self._complete = False
        self._keep_alive = False
        self.open = True

    def on_headers_complete(self) -> None:
        """The parser's callback: the answer's head is read (whether the connection stays open is known)."""
        self._keep_alive = self._parser.should_keep_alive()

    def on_body(self, body: bytes) -> None:
        """The parser's callback: a part of the answer's body."""
        self._body.append(body)

    def on_message_complete(self) -> None:
        """The parser's callback: the answer is complete."""
        self._complete = True

    def close(self) -> None:
        """Close the socket."""
        self.open = False
        self._socket.close()

    def exchange(
        self, method: str, path: str, body: bytes | None = None, headers: dict[str, str] | None = None
    ) -> tuple[int, bytes]:
        """Send ``method path`` (with ``body`` and ``headers``) and return the answer's status and body.

        A connection the server closed, or an answer that is not HTTP, raises an ``OSError``
        (``ProtocolError`` for the latter) and closes this connection.
        """
        lines = [
            f"{method} {path} HTTP/1.1",
            *(f"{name}: {value}" for name, value in (headers or {}).items()),
        ]
        if any(c in line for line in lines for c in "\r\n"):
            raise ValueError("a request line or header holds a line break")
        head = "\r\n".join(lines).encode("latin-1")
        sends = body is not None or method in ("POST", "PUT", "PATCH")
        length = b"\r\nContent-Length: %d" % len(body or b"") if sends else b""
        request = b"%s\r\nHost: %s%s\r\n\r\n%s" % (head, self._host, length, body or b"")
        self._body, self._complete = [], False
        try:
            self._socket.sendall(request)
            while not self._complete:
                data = self._socket.recv(65536)
                if not data:
                    raise ConnectionError("the server closed the connection")
                self._parser.feed_data(data)
        except httptools.HttpParserError as error:
            self.close()
            raise ProtocolError(f"not an HTTP answer: {error}") from error
        except BaseException:
            self.close()
            raise
        if not self._keep_alive:
            self.close()
        return self._parser.get_status_code(), b"".join(self._body)


class RetryingClient:
    """``get``/``post`` returning decoded JSON; transport errors and 503s are retried.

    Args:
        base_url: the server, e.g. ``http://127.0.0.1:8000`` (``https`` works too).
        patience: how many seconds one request may keep failing before giving up.
        observer: called after every answered request (the load benchmark records latencies).
    """

    def __init__(self, base_url: str, *, patience: float = 60.0, observer: Observer | None = None) -> None:
        url = urlsplit(base_url)
        if url.scheme not in ("http", "https") or not url.hostname:
            raise ValueError(f"base_url must be an http(s) address, not {base_url!r}")
        self._https = url.scheme == "https"
        self._host = url.hostname
        self._port = url.port or (443 if self._https else 80)
        self._prefix = url.path.rstrip("/")
        self._connection: Connection | None = None
        self.patience = patience
        self.observer = observer
        self.retries = 0

    def close(self) -> None:
        """Close the connection."""
        if self._connection is not None:
            self._connection.close()
            self._connection = None

    def _exchange(
        self, method: str, path: str, body: dict[str, Any] | None, extra: dict[str, str]
    ) -> tuple[int, bytes]:
        data = None if body is None else json.dumps(body).encode()
        headers = {"Accept": "application/json", **extra}
        if data is not None:
            headers["Content-Type"] = "application/json"
        while True:
            reused = self._connection is not None and self._connection.open
            if not reused:
                self._connection = Connection(self._host, self._port, https=self._https)
            connection = self._connection
            assert connection is not None
            try:
                return connection.exchange(method, self._prefix + path, data, headers)
            except TransportError:
                self.close()
                if not reused:
                    raise
                # A kept-alive connection the server had closed: send once more on a new one.

    def request(
        self,
        method: str,
        path: str,
        body: dict[str, Any] | None = None,
        headers: dict[str, str] | None = None,
    ) -> Any:
        """Send until answered (within ``patience``); ``BotError`` for any other error status."""
        deadline = time.monotonic() + self.patience
        pause = 0.05
        while True:
            started = time.perf_counter()
            try:
                status, content = self._exchange(method, path, body, headers or {})
            except TransportError as error:
                reason = type(error).__name__
            else:
                if self.observer is not None:
                    self.observer(method, path, status, time.perf_counter() - started)
                if status != 503:
                    if status >= 400:
                        detail = content[:200].decode("utf-8", "replace")
                        raise BotError(f"{method} {path} -> {status}: {detail}")
                    return json.loads(content)
                reason = "503"
            if time.monotonic() > deadline:
                raise BotError(f"{method} {path}: still failing ({reason}) after {self.patience:.0f} s")
            self.retries += 1
            time.sleep(pause)
            pause = min(pause * 2, 1.0)

    def get(self, path: str) -> Any:
        """``GET path``."""
        return self.request("GET", path)

    def post(
        self, path: str, body: dict[str, Any] | None = None, headers: dict[str, str] | None = None
    ) -> Any:
        """``POST path`` with a JSON body (and ``headers``, e.g. the experimenter's ``Authorization``)."""
        return self.request("POST", path, body, headers)
