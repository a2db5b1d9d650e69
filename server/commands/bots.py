"""``icpl bots``: simulated participants playing whole sessions through the HTTP API."""

from __future__ import annotations

import argparse
import math
import os
import secrets
import sys
import time
from pathlib import Path

from server.bots.answers import LikertModel
from server.bots.client import BotError, RetryingClient
from server.bots.player import BotConfig
from server.bots.runner import run_bots
from server.definition.loader import load_study
from server.settings import Settings
from study.robots.registry import HUMANS

NAME = "bots"
HELP = "Play complete study sessions with simulated humans (for tests and a dry run)."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``icpl bots``."""
    parser.add_argument("--url", default="http://127.0.0.1:8000", help="the study server")
    parser.add_argument(
        "--token-file",
        type=Path,
        help="a file holding the experimenter token (default: the ICPL_EXPERIMENTER_TOKEN variable)",
    )
    parser.add_argument("--participants", type=int, default=4, help="sessions to play (default 4)")
    parser.add_argument("--concurrency", type=int, default=4, help="sessions at once (default 4)")
    parser.add_argument("--human", default="optimistic", help=f"human model, one of {sorted(HUMANS)}")
    parser.add_argument("--beta", type=float, default=float("inf"), help="rationality β (default inf)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bots' choices (default 0)")
    parser.add_argument("--patience", type=float, default=60.0, help="seconds a request may keep failing")
    parser.add_argument(
        "--paced", action="store_true", help="wait the reported response time (0.4-2.5 s) before each step"
    )
    parser.add_argument(
        "--likert-shift",
        action="append",
        default=[],
        metavar="PARTNER=POINTS",
        help="add POINTS to the survey answers' latent score for the partner with key PARTNER "
        "(repeatable; a planted effect, server/bots/answers.py)",
    )
    parser.add_argument(
        "--likert-performance",
        type=float,
        default=1.0,
        help="weight of the last round's %% of optimal in the survey answers, 0 to 1 (default 1)",
    )
    parser.add_argument(
        "--likert-trait",
        type=float,
        default=0.0,
        help="sd of a bot's leniency shared by every item (default 0)",
    )
    parser.add_argument(
        "--likert-noise", type=float, default=0.6, help="sd of each answer's own noise (default 0.6)"
    )
    parser.add_argument(
        "--study",
        type=Path,
        default=None,
        help="the server's study file, for the comprehension check's answers (default: ICPL_STUDY_FILE)",
    )


def _answers(
    url: str, path: Path | None, patience: float, likert: LikertModel
) -> tuple[tuple[str, str], ...]:
    """The comprehension answers of the study file, checked to be the one the server runs.

    ``ValueError`` too when ``likert`` shifts a partner the study does not have.
    """
    study = load_study(path or Settings().study_file)
    partners = {p.key for p in study.definition.partners}
    unknown = sorted({key for key, _ in likert.shifts} - partners)
    if unknown:
        raise ValueError(
            f"--likert-shift names no partner of the study: {unknown}; choose from {sorted(partners)}"
        )
    answers = tuple((item.key, item.answer) for item in study.definition.comprehension.items)
    if not answers:
        return ()
    client = RetryingClient(url, patience=patience)
    try:
        served = client.get("/api/health")["study"]
    finally:
        client.close()
    if served != study.hash:
        raise ValueError(f"the server runs study {served[:12]}, not {study.hash[:12]} ({path}); pass --study")
    return answers


def likert_model(args: argparse.Namespace) -> LikertModel:
    """The survey answer model of the ``--likert-*`` options; ``ValueError`` for a malformed one."""
    shifts = []
    for text in args.likert_shift:
        key, sep, points = text.partition("=")
        try:
            value = float(points)
        except ValueError:
            value = math.nan
        if not sep or not key.strip() or not math.isfinite(value):
            raise ValueError(f"--likert-shift takes PARTNER=POINTS, e.g. bal=1.5, not {text!r}")
        shifts.append((key.strip(), value))
    return LikertModel(tuple(shifts), args.likert_performance, args.likert_trait, args.likert_noise)


def _credential(token_file: Path | None) -> str:
    """The experimenter token from ``token_file`` or ``ICPL_EXPERIMENTER_TOKEN`` ("" when neither has one)."""
    if token_file is not None:
        try:
            return token_file.read_text().strip()
        except OSError:
            return ""
    return os.environ.get("ICPL_EXPERIMENTER_TOKEN", "").strip()


def run(args: argparse.Namespace) -> int:
    """Play the sessions and print one summary line."""
    if args.human not in HUMANS:
        print(f"icpl bots: unknown --human {args.human!r}; choose one of {sorted(HUMANS)}", file=sys.stderr)
        return 2
    if args.participants < 1 or args.concurrency < 1 or args.seed < 0 or not args.beta > 0:
        print(
            "icpl bots: --participants and --concurrency must be >= 1, --seed >= 0, --beta > 0",
            file=sys.stderr,
        )
        return 2
    try:
        likert = likert_model(args)
    except ValueError as error:
        print(f"icpl bots: {error}", file=sys.stderr)
        return 2
    credential = _credential(args.token_file)
    if not credential:
        print(
            "icpl bots: bots need the experimenter token: set ICPL_EXPERIMENTER_TOKEN or use --token-file",
            file=sys.stderr,
        )
        return 2
    try:
        answers = _answers(args.url, args.study, args.patience, likert)
    except (ValueError, BotError) as error:
        print(f"icpl bots: {error}", file=sys.stderr)
        return 2
    config = BotConfig(
        args.human, args.beta, args.seed, secrets.token_hex(4), args.patience, args.paced, answers, likert
    )
    started = time.monotonic()
    try:
        results = run_bots(args.url, credential, args.participants, args.concurrency, config)
    except BotError as error:
        print(f"icpl bots: {error}", file=sys.stderr)
        return 1
    seconds = time.monotonic() - started
    steps = sum(r.steps for r in results)
    retries = sum(r.retries for r in results)
    print(
        f"{len(results)} sessions complete in {seconds:.1f} s ({len(results) / seconds:.2f} sessions/s, "
        f"{steps / seconds:.0f} steps/s, {retries} retries)"
    )
    return 0
