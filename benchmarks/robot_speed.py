"""Per-game time and per-decision latency of every registered robot.

Two decluttering configurations, both under the ``paper`` preset:

- *simulation*: one object of each type, 6 rounds (section 5);
- *user study*: the pilot study's layout (``server/studies/pilot.toml``, ``[task] layout``) and its
  3 rounds per partner.

Each robot plays ``GAMES`` random configurations of each with the β = 1 optimistic human (the
robot settings of the preset; Prag-Ped and BaPL with their default lookaheads; BaPL knows how many
rounds the game lasts, as in a study). The first game of each robot is a warm-up and is not
counted. A game's time includes building the robot (and any solution it precomputes), but not
building the game; every ``decide`` call is timed on its own. One BLAS thread, as ``icpl`` runs
(``server.cli.SINGLE_THREADED_BLAS``), so a decision runs on one core. Writes
``benchmarks/results/robot_speed.md`` with the machine's load average before and after.

``--baseline TREE`` measures the same robots with the ``study`` package of another checkout
(``TREE``, e.g. a ``git worktree`` of ``main``) beside this one: each measurement runs in a
process of its own, the two checkouts alternating robot by robot, so both see the same minutes
of the machine. It writes ``robot_speed_side_by_side.md`` (or ``--out``).

Run: ``.venv/bin/python benchmarks/robot_speed.py [GAMES] [--baseline TREE] [--robots LIST] [--out FILE]``
"""

# ruff: noqa: E402 (the BLAS threads are fixed before numpy is imported)
from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # before numpy loads, as server.cli does

import argparse
import dataclasses
import json
import pathlib
import platform
import subprocess
import sys
import time
import tomllib
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

import study
from study.domains.decluttering import PRESETS, declutter_game, sample_configuration
from study.experiments import get_experiment, robot_parameters, settings_for, shared_parameters
from study.interaction import interact
from study.robots.base import Decision
from study.robots.registry import ROBOTS, make_human, make_robot

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "robot_speed.md"
AUTHORS = (
    "For scale only, not as a ratio: the team's notes (`paper-and-authors-code.md`) give about 0.86 s",
    "of one core per 6-round BaL or BaISL game for a faithful re-typing of the authors' code, measured on",
    "another machine before 2026-12-13 (the notes record neither the date nor the machine).",
)
"""The authors' per-game time, as an absolute figure with where it comes from."""


@dataclasses.dataclass
class TimedRobot:
    """Delegates to a robot and records the wall and CPU time of each ``decide``."""

    robot: Any
    latencies: list[float]
    cpu: list[float]

    @property
    def name(self) -> str:
        return str(self.robot.name)

    def initial_state(self) -> Any:
        return self.robot.initial_state()

    def start_round(self, state: Any) -> Any:
        return self.robot.start_round(state)

    def decide(self, state: Any, s: int) -> Decision:
        started, cpu_started = time.perf_counter(), time.process_time()
        decision: Decision = self.robot.decide(state, s)
        self.latencies.append(time.perf_counter() - started)
        self.cpu.append(time.process_time() - cpu_started)
        return decision

    def observe(self, state: Any, step: Any) -> Any:
        return self.robot.observe(state, step)


def user_study_layout() -> tuple[int, ...]:
    task = tomllib.loads((ROOT / "server" / "studies" / "pilot.toml").read_text())["task"]
    return tuple(task["layout"])


@dataclasses.dataclass(frozen=True)
class BenchmarkGame:
    """Game ``index`` of a benchmark: the game, the human's θ, the β = 1 optimistic human, and
    ``build``, which builds the robot (with what it shares in a simulation), to be timed."""

    index: int
    game: Any
    theta: int
    human: Any
    build: Callable[[], Any]


def benchmark_games(
    robot_name: str, counts: tuple[int, ...], rounds: int, games: int, **extra: Any
) -> Iterator[BenchmarkGame]:
    """A warm-up game and ``games`` more, each a fresh decluttering configuration of ``counts``
    (the ``paper`` preset, seed 2024), with the robot's parameters as ``figure3`` gives them."""
    preset = PRESETS["paper"]
    settings = settings_for(
        get_experiment("figure3"), robots=(robot_name,), humans=("optimistic",), counts=counts
    )
    rng = np.random.default_rng(2024)
    for i in range(games + 1):
        config = sample_configuration(rng, preset, counts)
        game = declutter_game(config, preset=preset)
        theta = config.true_hypothesis
        human = make_human("optimistic", game, theta, beta=1.0, may_noop=preset.humans_may_noop)

        def build(game: Any = game, i: int = i) -> Any:
            shared = shared_parameters(game, settings, preset.robot_beta)
            parameters = {**robot_parameters(robot_name, settings, 0.9, preset.robot_beta, shared), **extra}
            return make_robot(robot_name, game, seed=i, interaction_rounds=rounds, **parameters)

        yield BenchmarkGame(i, game, theta, human, build)


def measure(
    robot_name: str, counts: tuple[int, ...], rounds: int, games: int, **extra: Any
) -> dict[str, float]:
    game_seconds: list[float] = []
    latencies: list[float] = []
    cpu: list[float] = []
    for played in benchmark_games(robot_name, counts, rounds, games, **extra):
        i, game, theta, human = played.index, played.game, played.theta, played.human
        these: list[float] = []
        these_cpu: list[float] = []
        started = time.perf_counter()
        robot = played.build()
        interact(
            game,
            theta,
            TimedRobot(robot, these, these_cpu),
            human,
            rounds=rounds,
            rng=np.random.default_rng(i),
        )
        elapsed = time.perf_counter() - started
        if i:
            game_seconds.append(elapsed)
            latencies.extend(these)
            cpu.extend(these_cpu)
    ms = 1000 * np.array(latencies)
    cpu_ms = 1000 * np.array(cpu)
    return {
        "game_ms": 1000 * float(np.mean(game_seconds)),
        "median_ms": float(np.median(ms)),
        "p99_ms": float(np.percentile(ms, 99)),
        "max_ms": float(ms.max()),
        "cpu_median_ms": float(np.median(cpu_ms)),
        "cpu_p99_ms": float(np.percentile(cpu_ms, 99)),
        "decisions": float(ms.size),
    }


CASES = (("simulation", (1, 1, 1), 6), ("user study", user_study_layout(), 3))


def _commit(tree: pathlib.Path) -> str:
    done = subprocess.run(
        ["git", "-C", str(tree), "log", "-1", "--format=%h %s"], capture_output=True, text=True
    )
    return done.stdout.strip() or "not a git checkout"


def _measured_in(
    tree: pathlib.Path, robot: str, counts: tuple[int, ...], rounds: int, games: int
) -> dict[str, float] | None:
    """``measure`` in a process of its own importing ``study`` from ``tree`` (``None``: no such robot)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    command = [
        sys.executable,
        str(pathlib.Path(__file__).resolve()),
        "--measure",
        robot,
        ",".join(map(str, counts)),
    ]
    command += [str(rounds), str(games)]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    answer = json.loads(done.stdout.splitlines()[-1])
    if not pathlib.Path(answer["study"]).is_relative_to(tree):
        raise RuntimeError(f"the measurement imported study from {answer['study']}, not from {tree}")
    measured: dict[str, float] | None = answer["measured"]
    return measured


def _row(label: str, counts: tuple[int, ...], robot: str, rounds: int, m: dict[str, float]) -> str:
    return (
        f"| {label} {counts} | {robot} | {rounds} | {m['game_ms']:.1f} "
        f"| {m['median_ms']:.2f} | {m['p99_ms']:.2f} | {m['max_ms']:.2f} "
        f"| {m['cpu_median_ms']:.2f} | {m['cpu_p99_ms']:.2f} | {m['decisions']:.0f} |"
    )


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def side_by_side(baseline: pathlib.Path, robots: list[str], games: int, out: pathlib.Path) -> None:
    """Every robot measured with ``baseline``'s ``study`` and this checkout's, alternating."""
    here = ROOT
    lines = [
        "# Robot speed side by side: another checkout's `study` (before) and this one's (after)",
        "",
        f"Measured by `benchmarks/robot_speed.py {games} --baseline {baseline} --robots {','.join(robots)}`"
        f" on {platform.machine()}, Python {platform.python_version()}, {os.cpu_count()} cores, "
        f"{time.strftime('%Y-%m-%d %H:%M')}.",
        f"Before: `{baseline}` at {_commit(baseline)}.",
        f"After: `{here}` at {_commit(here)}.",
        "Each measurement is a process of its own (one BLAS thread), before and after alternating robot by",
        "robot. The β = 1 optimistic human, `paper` preset; the first game of each robot is a warm-up. Wall",
        "columns include waiting for a core while other work runs; CPU columns are the process's CPU time.",
        f"`uptime` at the start: {_uptime()}",
        "",
        "| configuration | robot | rounds | ms per game before / after | decide median (ms) before / after "
        "| decide p99 (ms) before / after | CPU median (ms) before / after | CPU p99 (ms) before / after "
        "| decisions before / after |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, counts, rounds in CASES:
        for robot in robots:
            before = _measured_in(baseline, robot, counts, rounds, games)
            after = _measured_in(here, robot, counts, rounds, games)
            assert after is not None, f"{robot} is not a robot of this checkout"

            def pair(
                key: str, digits: int, b: dict[str, float] | None = before, a: dict[str, float] = after
            ) -> str:
                return f"{'not there' if b is None else f'{b[key]:.{digits}f}'} / {a[key]:.{digits}f}"

            lines.append(
                f"| {label} {counts} | {robot} | {rounds} | {pair('game_ms', 1)} | {pair('median_ms', 2)} "
                f"| {pair('p99_ms', 2)} | {pair('cpu_median_ms', 2)} | {pair('cpu_p99_ms', 2)} "
                f"| {pair('decisions', 0)} |"
            )
            print(lines[-1], flush=True)
    lines += ["", f"`uptime` at the end: {_uptime()}"]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("games", nargs="?", type=int, default=30)
    parser.add_argument("--baseline", type=pathlib.Path, help="another checkout to measure beside this one")
    parser.add_argument("--robots", help="a comma-separated subset of the registry's robots")
    parser.add_argument("--out", type=pathlib.Path)
    parser.add_argument(
        "--measure", nargs=4, metavar=("ROBOT", "COUNTS", "ROUNDS", "GAMES"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.measure:
        robot, counts, rounds, games = args.measure
        layout = tuple(int(c) for c in counts.split(","))
        measured = measure(robot, layout, int(rounds), int(games)) if robot in ROBOTS else None
        print(json.dumps({"study": study.__file__, "measured": measured}))
        return
    robots = list(ROBOTS) if args.robots is None else args.robots.split(",")
    if args.baseline is not None:
        out = args.out or OUT.with_name("robot_speed_side_by_side.md")
        side_by_side(args.baseline.resolve(), robots, args.games, out)
        return
    games = args.games
    start_load = os.getloadavg()[0]
    lines = [
        "# Robot speed: per-game time and per-decision latency",
        "",
        f"Measured by `benchmarks/robot_speed.py {games}` on {platform.machine()}, "
        f"Python {platform.python_version()}, one process, {time.strftime('%Y-%m-%d %H:%M')}, "
        f"load average {start_load:.2f} at the start and LOAD_AT_END at the end (other work on the cores "
        "inflates the tails; re-run on a quiet machine for figures to quote).",
        "Each robot plays the β = 1 optimistic human, `paper` preset (robot β 1, λ 0.9, IG weight 10);",
        f"{games} games per robot and configuration after one warm-up game. A game's time includes",
        "building the robot, not the game. The decide columns are wall time (they include waiting for a",
        "core when other work runs); the CPU columns are this process's CPU time per decision.",
        *AUTHORS,
        "",
        "| configuration | robot | rounds | ms per game | decide median (ms) "
        "| decide p99 (ms) | decide max (ms) | CPU median (ms) | CPU p99 (ms) | decisions |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, counts, rounds in CASES:
        for robot_name in robots:
            lines.append(_row(label, counts, robot_name, rounds, measure(robot_name, counts, rounds, games)))
            print(lines[-1], flush=True)
    if "bapl" in robots:
        counts = user_study_layout()
        lines += [
            "",
            f"BaPL's `lookahead` on the user-study layout {counts}, 3 rounds (the default is the deepest",
            "whose p99 stays under half of the 20 ms budget):",
            "",
            "| lookahead | decide median (ms) | decide p99 (ms) | decide max (ms) "
            "| CPU p99 (ms) | decisions |",
            "|---|---|---|---|---|---|",
        ]
        for lookahead in (1, 2, 3, 4):
            m = measure("bapl", counts, 3, games, lookahead=lookahead)
            lines.append(
                f"| {lookahead} | {m['median_ms']:.2f} | {m['p99_ms']:.2f} | {m['max_ms']:.2f} "
                f"| {m['cpu_p99_ms']:.2f} | {m['decisions']:.0f} |"
            )
            print(lines[-1], flush=True)
    lines[2] = lines[2].replace("LOAD_AT_END", f"{os.getloadavg()[0]:.2f}")
    out = args.out or OUT
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
