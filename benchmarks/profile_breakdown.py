"""Where the server's CPU goes: a py-spy profile of the load run's workers, summed by layer.

Reads a profile that ``py-spy record --subprocesses --gil --format raw`` wrote of the server's
process tree (see ``benchmarks/results/request_cpu.md`` for the commands), keeps the samples of
the uvicorn workers, and puts each sample into the first layer of ``LAYERS`` that one of its
frames belongs to (so a robot's numpy work counts as the robot's, and SQLAlchemy called from a
view counts as SQLAlchemy). With ``--gil`` py-spy samples only the thread holding the
interpreter lock, so the shares are of the workers' Python time (the C work that releases the
lock, such as SQLite's own or a flush of the log, is left out).

Run: ``.venv/bin/python benchmarks/profile_breakdown.py PROFILE.txt [--calls PATTERN]``
"""

from __future__ import annotations

import argparse
import re
from collections import Counter
from pathlib import Path

LAYERS = [
    ("the robot's decision and state (study/)", r"\(study/"),
    ("flushing the SQLite log (sync_wal)", r"sync_wal"),
    ("waiting for the write gate", r"WriteGate"),
    ("SQLAlchemy and the sqlite3 driver", r"\(sqlalchemy/|sqlite3"),
    ("pydantic: validating and serialising", r"\(pydantic|pydantic_core|serialize_response|jsonable_encoder"),
    ("json", r"\(json/"),
    ("server/services (views, flow, steps)", r"\(server/services/"),
    ("server/db (prepared writes, engine)", r"\(server/db/"),
    ("the hop to the worker thread (anyio, queue, threading)", r"\(anyio/|\(queue\.py|\(threading\.py"),
    (
        "FastAPI's dependencies and parameters",
        r"solve_dependencies|request_params_to_args|Request\.json|Request\.body",
    ),
    (
        "HTTP: uvicorn, Starlette, FastAPI, the server's middleware",
        r"\(uvicorn/|\(starlette/|\(fastapi/|\(server/api/|\(asyncio/",
    ),
]


def samples(path: Path) -> list[tuple[str, int]]:
    """The workers' stacks (``;``-joined frames) and their sample counts."""
    found = []
    for line in path.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if count.isdigit() and "spawn_main" in stack:  # a worker: started by multiprocessing's spawn
            found.append((stack, int(count)))
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("profile", type=Path)
    parser.add_argument("--calls", help="also list the server functions under frames matching this regex")
    args = parser.parse_args()
    stacks = samples(args.profile)
    total = sum(count for _, count in stacks) or 1
    layers: Counter[str] = Counter()
    for stack, count in stacks:
        layer = next((name for name, pattern in LAYERS if re.search(pattern, stack)), "other")
        layers[layer] += count
    print(f"{total} samples of the workers")
    print("| Layer | share |")
    print("|---|---|")
    for name, count in layers.most_common():
        print(f"| {name} | {100 * count / total:.1f}% |")
    if args.calls:
        callers: Counter[str] = Counter()
        for stack, count in stacks:
            if re.search(args.calls, stack):
                frames = [re.sub(r":\d+\)$", ")", f) for f in stack.split(";") if "(server/" in f]
                callers[" < ".join(reversed(frames[-3:])) or "-"] += count
        for name, count in callers.most_common(15):
            print(f"{100 * count / total:5.1f}% {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
