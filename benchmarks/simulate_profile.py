"""Where the CPU time of the Figure 2 + Figure 3 grid goes, robot by robot and human by human.

Plays the first ``N`` configurations of ``icpl simulate --experiment figures2-3`` in one process,
as one worker process of the command plays its share (``server.simulation.runner``: one MaxEnt
fit store for all of them, where the code has one), and times every call the interaction makes
to a robot (``start_round``, ``decide``, ``observe``) and to a human model, by the CPU clock of
the process. Whatever else the configurations cost (building the games, the optimum, the
interaction loop, the rows) is "the rest". A player that fills a cache it shares with another
(the Prag-Ped solution of the Prag-Ped robot and the pedagogic human) is charged for what it
fills. It also counts MaxEnt's L-BFGS fits (``maximise``) and the fits asked for.

With ``--baseline TREE`` the same runs with another checkout's ``study`` first, in a child
process (``PYTHONPATH=TREE``), so that the two breakdowns come from the same minutes. Writes
``benchmarks/results/simulate_profile.md`` (or ``--out``) with the command, the machine's load
average and both tables.

Run: ``python benchmarks/simulate_profile.py [N] [--robot-betas LIST] [--baseline TREE] [--out FILE]``
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import pathlib
import subprocess
import sys
import time
from collections import defaultdict
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "simulate_profile.md"
ROBOT_CALLS = ("start_round", "decide", "observe")


class Timed:
    """A player whose method calls charge their CPU time to ``label`` in ``spent``."""

    def __init__(self, player: Any, label: str, spent: dict[str, float]) -> None:
        self._player, self._label, self._spent = player, label, spent

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._player, name)
        if not callable(value):
            return value

        def timed(*args: Any, **kwargs: Any) -> Any:
            started = time.process_time()
            try:
                return value(*args, **kwargs)
            finally:
                self._spent[self._label] += time.process_time() - started

        return timed


def breakdown(configs: int, robot_betas: tuple[float, ...]) -> dict[str, Any]:
    """CPU seconds per player of the first ``configs`` configurations, played in this process."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import study.experiments as experiments
    import study.robots.maxent as maxent

    spent: dict[str, float] = defaultdict(float)
    counts = {"fits": 0, "fits asked": 0}
    from study.robots.registry import make_human, make_robot

    maximise = maxent.maximise
    asked = maxent.MaxEntFits.weights

    def robot(name: str, *args: Any, **kwargs: Any) -> Any:
        return Timed(make_robot(name, *args, **kwargs), f"robot {name}", spent)

    def human(name: str, *args: Any, **kwargs: Any) -> Any:
        return Timed(make_human(name, *args, **kwargs), f"human {name}", spent)

    def counted_maximise(*args: Any, **kwargs: Any) -> Any:
        counts["fits"] += 1
        return maximise(*args, **kwargs)

    def counted_weights(self: Any, rounds: Any) -> Any:
        counts["fits asked"] += 1
        return asked(self, rounds)

    names = vars(experiments)  # the names run_configuration calls
    names["make_robot"], names["make_human"] = robot, human
    maxent.maximise = counted_maximise
    maxent.MaxEntFits.weights = counted_weights  # type: ignore[method-assign]
    settings = experiments.settings_for(experiments.get_experiment("figures2-3"), robot_betas=robot_betas)
    store: dict[str, Any] = {}
    if "fit_store" in inspect.signature(experiments.run_configuration).parameters:
        store["fit_store"] = maxent.MaxEntFitStore()
    started = time.process_time()
    for index, config in enumerate(experiments.configurations(settings, stop=configs)):
        experiments.run_configuration(settings, index, config, **store)
    total = time.process_time() - started
    return {"total": total, "spent": dict(spent), **counts}


def table(result: dict[str, Any]) -> list[str]:
    total = result["total"]
    rows = sorted(result["spent"].items(), key=lambda item: -item[1])
    rows.append(("the rest", total - sum(result["spent"].values())))
    lines = ["| who | CPU (s) | share |", "|---|---|---|"]
    lines += [f"| {who} | {seconds:.2f} | {100 * seconds / total:.0f} % |" for who, seconds in rows]
    lines.append(f"| **all** | **{total:.2f}** | |")
    lines += ["", f"MaxEnt fits asked for: {result['fits asked']}; L-BFGS fits run: {result['fits']}."]
    return lines


def _commit(tree: pathlib.Path) -> str:
    done = subprocess.run(
        ["git", "-C", str(tree), "log", "-1", "--format=%h %s"], capture_output=True, text=True
    )
    return done.stdout.strip()[:100] or "not a git checkout"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("configs", nargs="?", type=int, default=50)
    parser.add_argument(
        "--robot-betas", default="1", help="robot β, comma-separated (default: the paper's 1)"
    )
    parser.add_argument(
        "--baseline", help="another checkout whose code is profiled first, in the same minutes"
    )
    parser.add_argument("--out", help="the results file (default: benchmarks/results/simulate_profile.md)")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # the child's answer
    args = parser.parse_args()
    robot_betas = tuple(float(b) for b in args.robot_betas.split(","))
    if args.json:
        print(json.dumps(breakdown(args.configs, robot_betas)))
        return
    runs: list[tuple[str, pathlib.Path, dict[str, Any]]] = []
    trees = ([("before", pathlib.Path(args.baseline).resolve())] if args.baseline else []) + [("after", ROOT)]
    loads = []
    for label, tree in trees:
        loads.append(os.getloadavg()[0])
        command = [sys.executable, __file__, str(args.configs), "--robot-betas", args.robot_betas, "--json"]
        env = {**os.environ, "PYTHONPATH": str(tree)}
        done = subprocess.run(command, env=env, cwd=tree, capture_output=True, text=True, check=True)
        runs.append((label, tree, json.loads(done.stdout.splitlines()[-1])))
    lines = [
        "# Where the CPU time of the Figure 2 + 3 grid goes",
        "",
        f"The first {args.configs} configurations of `icpl simulate --experiment figures2-3 --robot-betas "
        f"{args.robot_betas}`, played in one process as one worker plays its share, "
        f"{time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cores; measured by "
        f"`benchmarks/simulate_profile.py {args.configs} --robot-betas {args.robot_betas}"
        + (f" --baseline {args.baseline}" if args.baseline else "")
        + "`. CPU time of the process; a player is charged for the calls the interaction makes to it.",
    ]
    for (label, tree, result), load in zip(runs, loads, strict=True):
        lines += ["", f"## {label}: `{tree}` at {_commit(tree)}", "", f"Load average before: {load:.2f}.", ""]
        lines += table(result)
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    lines += ["", f"`uptime` at the end: {uptime}"]
    out = pathlib.Path(args.out) if args.out else OUT
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
