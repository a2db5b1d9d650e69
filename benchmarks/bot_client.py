"""The bots' HTTP client: CPU per request of ``server.bots.client.Connection`` beside ``http.client``.

Starts the real server (one uvicorn worker on 127.0.0.1, a fresh SQLite database, the shipped
pilot study), joins one participant, and then sends ``GET /api/participants/<token>`` (the
consent page's view, the headers every answer carries) over one kept-alive connection with each
client in turn: the standard library's ``http.client`` (what the bots used before) and the bots'
own ``Connection`` (a socket and ``httptools``), ``--rounds`` times ``--requests`` requests each,
alternating, so both meet the same machine. It reports the client process's CPU (user and system,
``time.process_time``) per request for each. The server's CPU is not counted.

Writes ``benchmarks/results/bot_client.md``.

Run: ``.venv/bin/python benchmarks/bot_client.py [--rounds 6] [--requests 2000] [--port N]``
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from server.bots.client import Connection, RetryingClient  # noqa: E402
from tests.server.helpers import LiveServer, fresh_database  # noqa: E402

STUDY = ROOT / "server" / "studies" / "pilot.toml"
RESULTS = ROOT / "benchmarks" / "results" / "bot_client.md"
HEADERS = {"Accept": "application/json"}


def _stdlib(port: int) -> Callable[[str], bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)

    def get(path: str) -> bytes:
        connection.request("GET", path, headers=HEADERS)
        response = connection.getresponse()
        body = response.read()
        assert response.status == 200, response.status
        return body

    return get


def _bots(port: int) -> Callable[[str], bytes]:
    connection = Connection("127.0.0.1", port)

    def get(path: str) -> bytes:
        status, body = connection.exchange("GET", path, headers=HEADERS)
        assert status == 200, status
        return body

    return get


def _cpu_ms_per_request(get: Callable[[str], bytes], path: str, requests: int) -> float:
    json.loads(get(path))  # the same answer both ways, and a warm connection
    started = time.process_time()
    for _ in range(requests):
        json.loads(get(path))
    return 1000 * (time.process_time() - started) / requests


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True, check=False).stdout.strip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--requests", type=int, default=2000)
    parser.add_argument("--port", type=int)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    if not 1 <= args.rounds <= 50 or not 1 <= args.requests <= 100_000:
        print("bot_client.py: --rounds 1..50, --requests 1..100000", file=sys.stderr)
        return 2
    uptime_before = _uptime()
    figures: dict[str, list[float]] = {"http.client": [], "Connection (httptools)": []}
    with tempfile.TemporaryDirectory() as folder, fresh_database(Path(folder), "sqlite") as url:
        server = LiveServer(url, STUDY, port=args.port).start()
        try:
            client = RetryingClient(server.url)
            auth = {"Authorization": f"Bearer {server.experimenter}"}
            joined = client.post("/api/participants", {"kind": "bot", "prolific_pid": "bench"}, auth)
            client.close()
            path = f"/api/participants/{joined['token']}"
            size = len(_bots(server.port)(path))
            makers = {"http.client": _stdlib, "Connection (httptools)": _bots}
            for _ in range(args.rounds):
                for name, make in makers.items():
                    figures[name].append(_cpu_ms_per_request(make(server.port), path, args.requests))
        finally:
            server.stop()
    uptime_after = _uptime()
    command = " ".join(
        shlex.quote(p) for p in [".venv/bin/python", "benchmarks/bot_client.py", *sys.argv[1:]]
    )
    lines = [
        "# The bots' HTTP client: CPU per request",
        "",
        f"Command: `{command}`",
        "",
        f"Machine: {os.cpu_count()} cores, {platform.platform()}, Python {platform.python_version()}; "
        "the client and the server (one uvicorn worker) share the cores.",
        "",
        f"`uptime` before: `{uptime_before}`; after: `{uptime_after}`.",
        "",
        f"`GET /api/participants/<token>` ({size} bytes of JSON, the server's security headers), "
        f"{args.requests} requests per round over one kept-alive connection, {args.rounds} rounds "
        "alternating the two clients; the client process's CPU (user + system), the answer decoded "
        "with `json.loads` in both.",
        "",
        "| Client | CPU per request, each round (ms) | median (ms) |",
        "|---|---|---|",
        *[
            f"| {name} | {', '.join(f'{v:.3f}' for v in values)} | {statistics.median(values):.3f} |"
            for name, values in figures.items()
        ],
        "",
    ]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
