"""CPU per phase of ``icpl check-study`` on a study file, every phase in this one process.

The phases are those of ``server.preflight.check.run_check`` and ``server.preflight.outputs.write``,
run one after another with one worker (so every CPU second is counted where it is spent):
importing the pre-flight, parsing the study, the simulated sessions (per simulated human, split
into the participants compared counterfactually and the others), the robots' timed decisions
(``cost``), the power by simulation, the tables and the figures. A second section runs the
command itself on ``--workers`` processes, as an experimenter does, under ``/usr/bin/time``-like
accounting (wall, and CPU of this process and its reaped children). One BLAS thread, as ``icpl``
runs. Writes ``benchmarks/results/check_study_phases.md`` with the load average before and after.

Run: ``.venv/bin/python benchmarks/check_study_phases.py [STUDY.toml] [--workers 2]``
"""

# ruff: noqa: E402 (the BLAS threads are fixed before numpy is imported)
from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # before numpy loads, as server.cli does

import argparse
import pathlib
import platform
import resource
import subprocess
import sys
import tempfile
import time
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "check_study_phases.md"


class Clock:
    """Wall and CPU seconds of this process since the last ``lap``."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, float, float]] = []
        self._wall, self._cpu = time.perf_counter(), time.process_time()

    def lap(self, phase: str) -> None:
        wall, cpu = time.perf_counter(), time.process_time()
        self.rows.append((phase, wall - self._wall, cpu - self._cpu))
        self._wall, self._cpu = wall, cpu


def phases(study_file: pathlib.Path) -> list[tuple[str, float, float]]:
    """Every phase of a one-worker pre-flight of ``study_file``: ``(phase, wall s, CPU s)``.

    ``run_check`` runs as the command runs it; its tasks, the decision timing and the power are
    timed by wrapping the functions it calls (``runner.play``, ``cost.decision_times``,
    ``check.power_rows``), so nothing is run twice.
    """
    clock = Clock()
    from server.definition.loader import load_study
    from server.preflight import check, cost, runner
    from server.preflight.outputs import write
    from server.preflight.sessions import simulated_humans

    clock.lap("import the pre-flight (numpy, scipy, matplotlib, the server's modules)")
    study = load_study(study_file)
    options = check.default_options(study, simulated_humans())
    clock.lap("parse the study, the options")
    spent: dict[str, list[float]] = {}

    def timed(label: Any, function: Any) -> Any:
        """``function``, adding its wall and CPU time to ``spent[label]`` (``label(*args)`` if callable)."""

        def wrapper(*args: Any) -> Any:
            key = label(*args) if callable(label) else label
            started_wall, started_cpu = time.perf_counter(), time.process_time()
            result = function(*args)
            entry = spent.setdefault(key, [0.0, 0.0])
            entry[0] += time.perf_counter() - started_wall
            entry[1] += time.process_time() - started_cpu
            return result

        return wrapper

    def task_label(_source: str, task: runner.Task) -> str:
        kind = "compared (2 sessions + replays)" if task.compare else "others (1 session)"
        return f"simulate {task.human.label}, participants {kind}"

    runner.play = timed(task_label, runner.play)
    cost.decision_times = timed(
        f"time the decisions ({check.COST_PARTICIPANTS} sessions)", cost.decision_times
    )
    check.power_rows = timed("power by simulation (every human and contrast)", check.power_rows)
    with runner.Workers(1) as workers:
        preflight = check.run_check(study, options, workers=workers)
        clock.lap("-")
        timing = study.definition.timing
        with tempfile.TemporaryDirectory() as folder:
            write(
                preflight, pathlib.Path(folder), timing.estimated_minutes, timing.time_limit_minutes, workers
            )
        clock.lap("figures, preflight.md/.json/.html")
    rest = clock.rows.pop(-2)
    inside = [(label, wall, cpu) for label, (wall, cpu) in spent.items()]
    others = (
        "run_check's tables and findings",
        rest[1] - sum(w for _, w, _ in inside),
        rest[2] - sum(c for *_, c in inside),
    )
    return [*clock.rows[:-1], *inside, others, clock.rows[-1]]


def command(study_file: pathlib.Path, workers: int) -> tuple[float, float]:
    """Wall and CPU seconds of ``icpl check-study`` on ``workers`` processes (CPU of its reaped children)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        env = {**os.environ, "ICPL_PREFLIGHT_DIR": folder}
        argv = ["check-study", str(study_file), "--out", folder, "--workers", str(workers), "--quiet"]
        subprocess.run([sys.executable, "-m", "server.cli", *argv], cwd=ROOT, env=env, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return time.perf_counter() - started, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", type=pathlib.Path, default=ROOT / "server/studies/pilot.toml")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    load_before = os.getloadavg()
    wall, cpu = command(args.study, args.workers)
    load_middle = os.getloadavg()
    rows = phases(args.study)
    load_after = os.getloadavg()
    study = (
        args.study.resolve().relative_to(ROOT) if args.study.resolve().is_relative_to(ROOT) else args.study
    )
    lines = [
        f"# Phases of `icpl check-study {study}`",
        "",
        f"Command: `.venv/bin/python benchmarks/check_study_phases.py {study} --workers {args.workers}`",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
        f"{time.strftime('%Y-%m-%d %H:%M')}; load average (1 min) {load_before[0]:.2f} before, "
        f"{load_middle[0]:.2f} between the two parts, {load_after[0]:.2f} after (other work on the "
        "cores inflates every figure).",
        "",
        f"## The command on {args.workers} workers",
        "",
        f"{wall:.1f} s wall, {cpu:.1f} s CPU (the command and its workers).",
        "",
        "## Every phase in one process (one worker)",
        "",
        "| Phase | Wall (s) | CPU (s) |",
        "|---|---:|---:|",
        *(f"| {phase} | {w:.2f} | {c:.2f} |" for phase, w, c in rows if phase != "-"),
        "",
    ]
    OUT.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
