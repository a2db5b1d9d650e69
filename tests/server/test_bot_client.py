"""``server.bots.client.Connection``: the bots' HTTP/1.1 connection, against a scripted peer on loopback.

The peer is a real socket server that answers each request it reads with the next of its
scripted answers, on the one connection it accepts, so a client that opened a second
connection, or misread where an answer ends, would hang up or get the wrong answer.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from server.bots.client import Connection, ProtocolError


@contextmanager
def peer(answers: list[bytes], host: str = "127.0.0.1") -> Iterator[tuple[int, list[bytes]]]:
    """A server on a free loopback port accepting one connection; yields its port and the requests read."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    listener = socket.create_server((host, 0), family=family)
    requests: list[bytes] = []

    def serve() -> None:
        try:
            connection, _ = listener.accept()
        except OSError:  # closed before the client's connection was accepted: nothing to answer
            return
        with connection:
            for answer in answers:
                data = b""
                while b"\r\n\r\n" not in data:
                    chunk = connection.recv(65536)
                    if not chunk:
                        return
                    data += chunk
                head, _, body = data.partition(b"\r\n\r\n")
                length = [
                    int(line.split(b":")[1])
                    for line in head.split(b"\r\n")
                    if line.lower().startswith(b"content-length")
                ]
                while length and len(body) < length[0]:
                    body += connection.recv(65536)
                requests.append(data if not length else head + b"\r\n\r\n" + body)
                connection.sendall(answer)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield listener.getsockname()[1], requests
    finally:
        listener.close()
        thread.join(timeout=5)


def test_answers_are_read_whole_and_the_connection_is_kept_alive():
    answers = [
        b'HTTP/1.1 200 OK\r\nContent-Length: 7\r\nX-A: 1\r\n\r\n{"a":1}',
        b'HTTP/1.1 201 Created\r\nTransfer-Encoding: chunked\r\n\r\n3\r\n{"b\r\n4\r\n":2}\r\n0\r\n\r\n',
        b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\n\r\n",
    ]
    with peer(answers) as (port, requests):
        connection = Connection("127.0.0.1", port)
        assert connection.exchange("GET", "/one", headers={"Accept": "application/json"}) == (200, b'{"a":1}')
        assert connection.exchange("POST", "/two", b'{"x": 1}') == (201, b'{"b":2}')
        assert connection.exchange("POST", "/three") == (404, b"")
        assert connection.open
        connection.close()
    assert (
        requests[0].startswith(b"GET /one HTTP/1.1\r\n")
        and b"\r\nAccept: application/json\r\n" in requests[0]
    )
    assert f"\r\nHost: 127.0.0.1:{port}\r\n".encode() in requests[0]
    assert requests[1].endswith(b'\r\nContent-Length: 8\r\n\r\n{"x": 1}')
    assert requests[2].endswith(b"\r\nContent-Length: 0\r\n\r\n")


def test_an_answer_that_closes_the_connection_closes_it_here_too():
    with peer([b"HTTP/1.1 200 OK\r\nConnection: close\r\nContent-Length: 2\r\n\r\nok"]) as (port, _):
        connection = Connection("127.0.0.1", port)
        assert connection.exchange("GET", "/") == (200, b"ok")
        assert not connection.open


def test_a_connection_the_server_dropped_or_garbage_is_an_oserror_and_closes():
    with peer([]) as (port, _):
        connection = Connection("127.0.0.1", port)
        with pytest.raises(OSError):
            connection.exchange("GET", "/")
        assert not connection.open
    with peer([b"SMTP ready\r\n\r\n"]) as (port, _):
        connection = Connection("127.0.0.1", port)
        with pytest.raises(ProtocolError):
            connection.exchange("GET", "/")
        assert not connection.open


def test_a_line_break_in_a_header_is_refused_before_anything_is_sent():
    with peer([]) as (port, requests):
        connection = Connection("127.0.0.1", port)
        with pytest.raises(ValueError, match="line break"):
            connection.exchange("GET", "/", headers={"X-A": "1\r\nX-B: 2"})
        connection.close()
    assert requests == []


def test_an_ipv6_literal_is_bracketed_in_the_host_header():
    with peer([b"HTTP/1.1 204 No Content\r\n\r\n"], host="::1") as (port, requests):
        connection = Connection("::1", port)
        assert connection.exchange("GET", "/") == (204, b"")
        connection.close()
    assert f"\r\nHost: [::1]:{port}\r\n".encode() in requests[0]
