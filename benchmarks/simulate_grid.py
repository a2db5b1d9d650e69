"""Wall time of the full Figure 2 + Figure 3 decluttering grid, run by the real command.

Runs ``icpl simulate --experiment figures2-3`` (100 configurations x every robot x 3 humans x
β in {inf, 1} x 6 rounds) as a subprocess with ``--workers`` processes, then the same grid with
one robot at a time to show where the time goes. Robots missing from the registry are left out
and named. The machine's load average is recorded beside each time, since other work on the
same cores slows a run down. Writes ``benchmarks/results/simulate_grid.md``, or
``simulate_grid_<robots>.md`` for a ``--robots`` subset. With ``--cluster ADDRESS`` the whole grid
runs on ``--workers`` processes and on that Dask cluster (``local:N`` or a scheduler's address),
one after the other in the same minutes, into ``simulate_grid_cluster.md``. With ``--baseline TREE``
the whole grid runs with the code of another checkout (``TREE``, e.g. a ``git worktree`` of
``main``, imported through ``PYTHONPATH``) and with this one's, alternating ``--repeat`` times,
into ``simulate_grid_side_by_side.md``, saying whether the two runs' result tables are the same
byte for byte.

Run: ``python benchmarks/simulate_grid.py [--robots LIST] [--workers W] [--preset P] [--no-per-robot]
[--cluster ADDRESS] [--baseline TREE [--repeat N] [--robot-betas LIST] [--out FILE]]``
"""

from __future__ import annotations

import argparse
import os
import pathlib
import resource
import subprocess
import tempfile
import time

from study.experiments import get_experiment
from study.robots.registry import ROBOTS

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "simulate_grid.md"
ICPL = ROOT / ".venv" / "bin" / "icpl"
PYTHON = ROOT / ".venv" / "bin" / "python"
RESULT_FILES = ("games.csv", "results.csv", "paired.csv")
"""The tables of a run that must be the same byte for byte whatever code computed them faster."""


def timed_run(
    robots: tuple[str, ...],
    workers: int,
    preset: str,
    cluster: str | None = None,
    tree: pathlib.Path | None = None,
    keep: dict[str, bytes] | None = None,
    cpu: list[float] | None = None,
    robot_betas: str | None = None,
) -> tuple[float, float]:
    """Seconds of wall time of one grid run and the 1-minute load average just before it.

    With ``tree`` the command imports ``study`` and ``server`` from that checkout; ``keep``
    receives the contents of the run's result tables (``RESULT_FILES``) and ``cpu`` the CPU
    seconds of the command and its worker processes.
    """
    env = dict(os.environ) if tree is None else {**os.environ, "PYTHONPATH": str(tree)}
    if tree is not None:
        check = "import server.cli, study; print(server.cli.__file__); print(study.__file__)"
        found = subprocess.run([str(PYTHON), "-c", check], env=env, cwd=tree, capture_output=True, text=True)
        if not all(pathlib.Path(f).is_relative_to(tree) for f in found.stdout.split()):
            raise RuntimeError(f"PYTHONPATH={tree} does not import that checkout: {found.stdout}")
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as out:
        command = [str(ICPL), "simulate", "--experiment", "figures2-3", "--robots", ",".join(robots)]
        command += ["--preset", preset, "--workers", str(workers), "--out", out, "--quiet"]
        command += ["--cluster", cluster] if cluster else []
        command += ["--robot-betas", robot_betas] if robot_betas else []
        started, cpu_started = time.perf_counter(), _children_cpu()
        subprocess.run(command, check=True, capture_output=True, env=env, cwd=tree or ROOT)
        seconds = time.perf_counter() - started
        if cpu is not None:
            cpu.append(_children_cpu() - cpu_started)
        if keep is not None:
            keep.update({name: (pathlib.Path(out) / name).read_bytes() for name in RESULT_FILES})
        return seconds, load


def _children_cpu() -> float:
    """User and system CPU seconds of every finished child process (and theirs) so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _commit(tree: pathlib.Path) -> str:
    done = subprocess.run(
        ["git", "-C", str(tree), "log", "-1", "--format=%h %s"], capture_output=True, text=True
    )
    return done.stdout.strip() or "not a git checkout"


def side_by_side(args: argparse.Namespace, robots: tuple[str, ...]) -> None:
    """The whole grid with ``args.baseline``'s code and this checkout's, alternating ``args.repeat`` times."""
    baseline = pathlib.Path(args.baseline).resolve()
    out = pathlib.Path(args.out) if args.out else OUT.with_name("simulate_grid_side_by_side.md")
    lines = [
        "# Full Figure 2 + Figure 3 grid side by side: another checkout's code (before), this one's (after)",
        "",
        f"`icpl simulate --experiment figures2-3 --robots {','.join(robots)} --preset {args.preset} "
        f"--workers {args.workers}{f' --robot-betas {args.robot_betas}' if args.robot_betas else ''}` on "
        f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d %H:%M')},"
        f" measured by `benchmarks/simulate_grid.py --baseline {baseline} --repeat {args.repeat}"
        + (f" --robots {args.robots}" if args.robots else "")
        + (f" --robot-betas {args.robot_betas}" if args.robot_betas else "")
        + "`.",
        f"Before: `{baseline}` at {_commit(baseline)} (imported through `PYTHONPATH`).",
        f"After: `{ROOT}` at {_commit(ROOT)}.",
        "",
        "| run | code | wall time (s) | CPU time of all processes (s) | load average before "
        "| tables the same as before's |",
        "|---|---|---|---|---|---|",
    ]
    for run in range(1, args.repeat + 1):
        tables: dict[str, dict[str, bytes]] = {"before": {}, "after": {}}
        for label, tree in (("before", baseline), ("after", None)):
            cpu: list[float] = []
            kept = tables[label]
            seconds, load = timed_run(
                robots, args.workers, args.preset, tree=tree, keep=kept, cpu=cpu, robot_betas=args.robot_betas
            )
            same = "" if label == "before" else ("yes" if tables["after"] == tables["before"] else "**no**")
            lines.append(f"| {run} | {label} | {seconds:.1f} | {cpu[0]:.1f} | {load:.2f} | {same} |")
            print(lines[-1], flush=True)
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    lines += ["", f"`uptime` at the end: {uptime}"]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--no-per-robot", action="store_true")
    parser.add_argument("--robots", help="a comma-separated subset of the experiment's robots")
    parser.add_argument("--cluster", help="also run the grid on this Dask cluster (local:N or an address)")
    parser.add_argument("--baseline", help="another checkout whose code runs the grid beside this one's")
    parser.add_argument("--repeat", type=int, default=1, help="with --baseline: runs of each, alternating")
    parser.add_argument("--robot-betas", help="with --baseline: robot β to sweep (default: the experiment's)")
    parser.add_argument(
        "--out", help="with --baseline: the results file (default: simulate_grid_side_by_side.md)"
    )
    args = parser.parse_args()
    experiment = get_experiment("figures2-3")
    wanted = experiment.robots if args.robots is None else tuple(args.robots.split(","))
    robots = tuple(r for r in wanted if r in ROBOTS)
    missing = [r for r in wanted if r not in ROBOTS]
    if args.baseline:
        side_by_side(args, robots)
        return
    out = OUT if args.robots is None else OUT.with_name(f"simulate_grid_{'_'.join(robots)}.md")
    out = out.with_name("simulate_grid_cluster.md") if args.cluster else out
    lines = [
        "# Full Figure 2 + Figure 3 grid: wall time of `icpl simulate --experiment figures2-3`",
        "",
        f"{experiment.configs} configurations x {len(robots)} robots x {len(experiment.humans)} humans x "
        f"{len(experiment.betas)} β x {experiment.rounds} rounds, preset `{args.preset}`, "
        f"{args.workers} workers on {os.cpu_count()} cores, {time.strftime('%Y-%m-%d %H:%M')}.",
        "Measured by `benchmarks/simulate_grid.py` (the command as a subprocess, writing its files).",
    ]
    if missing:
        lines.append(f"Not in the registry at the time, so not run: {', '.join(missing)}.")
    lines += ["", "| robots | played on | wall time (s) | load average before |", "|---|---|---|---|"]
    runs: list[tuple[tuple[str, ...], str | None]] = [(robots, None)]
    if args.cluster:
        runs.append((robots, args.cluster))
    elif not args.no_per_robot:
        runs += [((r,), None) for r in robots]
    for subset, cluster in runs:
        seconds, load = timed_run(subset, args.workers, args.preset, cluster)
        on = f"`--cluster {cluster}`" if cluster else f"`--workers {args.workers}`"
        lines.append(f"| {','.join(subset)} | {on} | {seconds:.1f} | {load:.2f} |")
        print(lines[-1], flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
