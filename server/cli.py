"""The ``icpl`` command line: one entry point, one module per subcommand.

Each module in ``COMMANDS`` provides ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``; ``main`` dispatches to it. A command validates its options before doing
any work and exits non-zero with a one-line message on bad input.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from types import ModuleType

SINGLE_THREADED_BLAS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Set to 1 unless already set, before numpy loads: our matrices have a few hundred entries, and a
BLAS thread per core only contends with the simulation's worker processes and the server's
workers (docs/experiments.md, "Speed", says what they cost)."""


def single_threaded_blas() -> None:
    """Set each of ``SINGLE_THREADED_BLAS`` to 1 unless already set (child processes inherit it)."""
    for variable in SINGLE_THREADED_BLAS:
        os.environ.setdefault(variable, "1")


def private_files() -> None:
    """Create every new file readable by its owner only (the database, its logs, the exports).

    The data are participants' answers and the study's credentials; under the usual 022 umask
    the SQLite file and every export would be world-readable.
    """
    os.umask(0o077)


single_threaded_blas()

COMMANDS: tuple[str, ...] = (
    "server.commands.simulate",
    "server.commands.serve",
    "server.commands.db",
    "server.commands.bots",
    "server.commands.export",
    "server.commands.report",
    "server.commands.check_study",
)
"""Dotted module names of the subcommands, in the order ``--help`` lists them.

A subcommand ``NAME`` lives in ``server.commands.<NAME with - as _>`` (``check-study``:
``server.commands.check_study``)."""


def _load(name: str) -> ModuleType:
    return importlib.import_module(name)


def command_module(command: str) -> str | None:
    """The module of the subcommand called ``command``, or ``None`` if there is none."""
    module = f"server.commands.{command.replace('-', '_')}"
    return module if module in COMMANDS and "_" not in command else None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``icpl`` argument parser: with every subcommand, or only with ``command``'s if it is one.

    Each subcommand's module imports what it needs (the web server, the database, plotting), so
    importing them all costs about two seconds of CPU; a run of one command imports only its own.
    """
    parser = argparse.ArgumentParser(
        prog="icpl",
        description="Interactive Contribution Preference Learning: simulations and the study server.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    only = None if command is None else command_module(command)
    for module_name in COMMANDS if only is None else (only,):
        module = _load(module_name)
        subparser = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(subparser)
        subparser.set_defaults(run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``icpl``; returns the process exit code."""
    words = sys.argv[1:] if argv is None else argv
    args = build_parser(words[0] if words else None).parse_args(words)
    private_files()
    code: int = args.run(args)
    return code


if __name__ == "__main__":
    sys.exit(main())
