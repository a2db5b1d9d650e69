"""``icpl check-study``: simulate a study file before the first participant and say what it can show.

Every option is checked before any simulation; a bad one exits with status 2 and a one-line
message. The command never changes the study or the database: it writes ``preflight.md``,
``preflight.json``, ``preflight.html`` and PNG figures to ``--out`` and keeps the record as the
last pre-flight of the study version (``ICPL_PREFLIGHT_DIR``), which ``icpl serve`` and the dashboard
show. It exits 0 whatever it finds: the server refuses nothing because of a pre-flight.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from server.definition.loader import load_study
from server.preflight import store
from server.preflight.check import DEFAULT_PLANNED, DEFAULT_SIMULATED, default_options, run_check
from server.preflight.outputs import write
from server.preflight.runner import Workers
from server.preflight.sessions import NOISY, RATIONAL, simulated_humans
from server.settings import Settings
from server.simulation.progress import ProgressBar

NAME = "check-study"
HELP = (
    "Simulate a study file as the server would play it (every simulated human): distinguishability, "
    "expected outcomes, time, power, robot cost; writes preflight.md/.json/.html and figures."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``icpl check-study``."""
    parser.add_argument("study", type=Path, help="the study TOML file")
    parser.add_argument(
        "--participants",
        type=int,
        help=f"planned participants, for power and the detectable effect (default: the study's "
        f"[analysis] participants, else {DEFAULT_PLANNED})",
    )
    parser.add_argument(
        "--simulate",
        type=int,
        help=f"simulated participants per simulated human (default {DEFAULT_SIMULATED}, rounded up to "
        "whole Latin squares)",
    )
    parser.add_argument("--humans", help="human models, comma-separated (default: every one of study.humans)")
    parser.add_argument("--out", type=Path, help="output folder (default: ICPL_PREFLIGHT_DIR/<hash12>)")
    parser.add_argument("--database-url", help="stored sessions whose pace to use (default: the bots' pace)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulation (default 0)")
    parser.add_argument("--workers", type=int, help="processes (default: the machine's cores)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Check the options, run the pre-flight, write it and print the verdict."""
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    problems = [
        text
        for bad, text in (
            (args.participants is not None and args.participants < 2, "--participants must be at least 2"),
            (args.simulate is not None and args.simulate < 2, "--simulate must be at least 2"),
            (workers < 1, "--workers must be at least 1"),
            (args.seed < 0, "--seed must be non-negative"),
        )
        if bad
    ]
    if problems:
        print(f"icpl check-study: {problems[0]}", file=sys.stderr)
        return 2
    try:
        study = load_study(args.study)
        models = (
            None if args.humans is None else tuple(h.strip() for h in args.humans.split(",") if h.strip())
        )
        humans = simulated_humans(models, (RATIONAL, NOISY))
    except ValueError as error:
        print(f"icpl check-study: {error}", file=sys.stderr)
        return 2
    settings = Settings()
    out: Path = args.out or store.record_dir(settings.preflight_dir, study.hash)
    if out.exists() and not out.is_dir():
        print(f"icpl check-study: {out} exists and is not a folder", file=sys.stderr)
        return 2
    options = default_options(
        study,
        humans,
        planned=args.participants,
        simulated=args.simulate,
        seed=args.seed,
        workers=workers,
        database_url=args.database_url,
    )
    started = time.monotonic()
    sessions = len(options.humans) * options.simulated
    bar = None if args.quiet else ProgressBar(sessions, sys.stderr, label="check-study", unit="sessions")
    definition = study.definition
    try:
        with Workers(options.workers) as workers:  # one pool for the simulation, timing and figures
            preflight = run_check(study, options, workers=workers, on_done=bar.update if bar else None)
            out.mkdir(parents=True, exist_ok=True)
            timing = definition.timing
            write(preflight, out, timing.estimated_minutes, timing.time_limit_minutes, workers)
    except KeyboardInterrupt:
        print("\nicpl check-study: interrupted", file=sys.stderr)
        return 130
    kept = store.keep(out, settings.preflight_dir, study.hash)
    print(preflight.verdict())
    for finding in preflight.findings:
        print(f"  - {finding.kind}: {finding.text}")
    print(
        f"wrote {out}/preflight.md (and .json, .html, figures/) in {time.monotonic() - started:.1f} s"
        + ("" if kept.resolve() == out.resolve() else f"; kept as the last pre-flight in {kept}"),
        file=sys.stderr,
    )
    return 0
