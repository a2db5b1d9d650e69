"""``icpl simulate``: re-run the paper's simulated experiments and write their tables and figures.

Every option is read and checked (``study.experiments.check_settings``, the config file, the
output folder) before the first game is played; a bad one exits with status 2 and a one-line
message, including a configuration the chosen metric cannot score. Options a user does not give
come from the named experiment, then from the reward preset (robot ``β``, information-gain weight,
first learning round, whether humans may No-Op). ``--study`` takes the task (preset, layout,
rounds) and each simulated participant's rewards from a study file, drawn as the server draws them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import pathlib
import shlex
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, TypeVar

from server.simulation.figures import write_figures
from server.simulation.outputs import final_round_table, paired_table, write_results
from server.simulation.progress import ProgressBar, format_duration
from server.simulation.runner import ClusterError, check_cluster, run_all, where
from study.experiments import (
    EXPERIMENTS,
    Settings,
    check_settings,
    configurations,
    custom_experiment,
    format_beta,
    get_domain,
    get_experiment,
    paired_summary,
    settings_for,
    summarize,
)

NAME = "simulate"
HELP = "Re-run the paper's simulated experiments; write results.json/.csv, games.csv, paired.csv and figures."

_EPILOG = """\
examples:
  icpl simulate --list-experiments
  icpl simulate --experiment figure2 --robots bal,baisl --out results/figure2
  icpl simulate --experiment figure3 --preset authors-code --configs 30 --workers 2
  icpl simulate --experiment figures2-3 --cluster tcp://scheduler.example.org:8786
  icpl simulate --robots bal,baisl --humans optimistic --betas inf,1 --lambdas 0.9 --rounds 3
  icpl simulate --config-file same-preference.json --robots bal,baisl
  icpl simulate --experiment figure9 --metric baseline
  icpl simulate --study server/studies/pilot.toml --robots bal,baisl --robot-betas 1,5 --configs 200

A config file is a JSON list of objects with "human_values", "robot_values" and "counts" (one
entry per object type: heavy fragile, heavy non-fragile, light fragile) and optionally
"hypotheses" (a list of candidate human value vectors; default: the permutations of
human_values). Lists on the command line are comma-separated; a beta is "inf" or a number.
With --study, --configs is the number of simulated participants (default 100).
"""


class OptionError(ValueError):
    """An invalid option, reported as one line before any work."""


@dataclass(frozen=True)
class Plan:
    """A validated run: the settings, where to write and how to run."""

    settings: Settings
    out: pathlib.Path
    workers: int
    cluster: str | None
    progress: bool
    labels: dict[str, str]
    figure: str
    claim: str
    commands: dict[str, str]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options; values are parsed and checked in ``run`` so errors stay one line."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    what = parser.add_argument_group("what to run")
    what.add_argument("--experiment", metavar="NAME", help="a named experiment (see --list-experiments)")
    what.add_argument("--list-experiments", action="store_true", help="name the experiments and exit")
    what.add_argument(
        "--domain", metavar="NAME", help="declutter, dishwasher, space-fortress or space-fortress-figure-11"
    )
    what.add_argument("--robots", metavar="LIST", help="robots, e.g. bal,baisl,pragped,maxent,bapl")
    what.add_argument("--humans", metavar="LIST", help="human models: optimistic,expected,pedagogic")
    what.add_argument("--betas", metavar="LIST", help="human β values, 'inf' (rational) or numbers")
    what.add_argument("--configs", metavar="N", help="number of random configurations")
    what.add_argument("--config-file", metavar="FILE", help="run the configurations in this JSON file")
    what.add_argument(
        "--study", metavar="FILE", help="the task and participants' rewards of this study file (decluttering)"
    )
    what.add_argument("--counts", metavar="LIST", help="objects per type at the start of a round")
    what.add_argument("--rounds", metavar="N", help="rounds of interaction per game")
    science = parser.add_argument_group("rewards and robot settings (default: the preset's)")
    science.add_argument("--preset", metavar="NAME", help="reward preset: paper or authors-code")
    science.add_argument("--lambdas", "--lambda", metavar="LIST", help="BIRL λ values in (0.5, 1] (0.9)")
    science.add_argument(
        "--robot-betas", "--robot-beta", metavar="LIST", help="the robots' model of the human's β, swept"
    )
    science.add_argument(
        "--pedagogic-model", metavar="NAME", help="Prag-Ped's human model: conditioned (default) or marginal"
    )
    science.add_argument(
        "--pragped-lookahead",
        metavar="K",
        help="tree levels in which Prag-Ped's belief moves, or 'exact' (1)",
    )
    science.add_argument(
        "--metric", metavar="NAME", help="optimum (the paper's %% of optimal) or baseline (vs always waiting)"
    )
    science.add_argument("--info-gain-weight", metavar="X", help="weight of BaISL's information gain")
    science.add_argument(
        "--learning-starts-round", metavar="N", help="first round that updates beliefs (0-based)"
    )
    science.add_argument(
        "--humans-may-noop",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="humans may choose No-Op",
    )
    running = parser.add_argument_group("running")
    running.add_argument("--seed", metavar="S", help="seed of the whole run (default 0)")
    running.add_argument("--workers", metavar="W", help="processes (default: the machine's cores)")
    running.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="play on a Dask scheduler (tcp://HOST:8786), or local:N for a LocalCluster of N workers",
    )
    running.add_argument(
        "--out", metavar="DIR", help="output folder (default icpl-results/EXPERIMENT-PRESET)"
    )
    running.add_argument("--quiet", action="store_true", help="no progress bar")


_T = TypeVar("_T")


def _number(text: str, what: str, kind: Callable[[str], _T]) -> _T:
    try:
        return kind(text.strip())
    except ValueError:
        raise OptionError(
            f"{what} must be {'a whole number' if kind is int else 'a number'}, got {text!r}"
        ) from None


def _numbers(text: str, what: str, kind: Callable[[str], _T]) -> tuple[_T, ...]:
    return tuple(_number(part, what, kind) for part in text.split(","))


def _names(text: str) -> tuple[str, ...]:
    return tuple(part.strip() for part in text.split(",") if part.strip())


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    overrides: dict[str, Any] = {}
    for option, field in (("robots", "robots"), ("humans", "humans")):
        if getattr(args, option) is not None:
            overrides[field] = _names(getattr(args, option))
    if args.domain is not None:
        overrides["domain"] = args.domain
    if args.betas is not None:
        overrides["betas"] = _numbers(args.betas, "a human β", float)
    if args.lambdas is not None:
        overrides["lambdas"] = _numbers(args.lambdas, "λ", float)
    if args.counts is not None:
        overrides["counts"] = _numbers(args.counts, "an object count", int)
    if args.robot_betas is not None:
        overrides["robot_betas"] = _numbers(args.robot_betas, "a robot β", float)
    for option in ("metric", "pedagogic_model"):
        if getattr(args, option) is not None:
            overrides[option] = getattr(args, option).strip()
    if args.pragped_lookahead is not None:
        text = args.pragped_lookahead.strip()
        overrides["pragped_lookahead"] = (
            None if text == "exact" else _number(text, "--pragped-lookahead", int)
        )
    for option, what, kind in (
        ("configs", "--configs", int),
        ("rounds", "--rounds", int),
        ("info_gain_weight", "--info-gain-weight", float),
        ("learning_starts_round", "--learning-starts-round", int),
    ):
        if getattr(args, option) is not None:
            overrides[option] = _number(getattr(args, option), what, kind)
    if args.humans_may_noop is not None:
        overrides["humans_may_noop"] = args.humans_may_noop
    return overrides


def _check_out(out: pathlib.Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as error:
        raise OptionError(f"cannot write to the output folder {out}: {error.strerror or error}") from None


def _typed_command(args: argparse.Namespace) -> str:
    words = ["icpl", NAME]
    for key, value in vars(args).items():
        if key in ("command", "run", "list_experiments") or value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        words.append(flag if value is True else f"{flag}={value}")
    return shlex.join(words)


def _resolved_command(
    plan_settings: Settings, out: pathlib.Path, workers: int, config_file: str | None, study: str | None
) -> str:
    s = plan_settings
    words = ["icpl", NAME]
    if s.experiment != "custom":
        words.append(f"--experiment={s.experiment}")
    words += [
        f"--domain={s.domain}",
        f"--preset={s.preset}",
        f"--robots={','.join(s.robots)}",
        f"--humans={','.join(s.humans)}",
        f"--betas={','.join(format_beta(b) for b in s.betas)}",
        f"--lambdas={','.join(f'{lam:g}' for lam in s.lambdas)}",
    ]
    words += [f"--config-file={config_file}"] if config_file else [f"--configs={s.configs}"]
    words += [f"--study={study}"] if study else []
    words += [
        *([f"--counts={','.join(map(str, s.counts))}"] if s.counts and not study else []),
        f"--rounds={s.rounds}",
        f"--robot-betas={','.join(format_beta(b) for b in s.robot_betas)}",
        f"--metric={s.metric}",
        f"--pedagogic-model={s.pedagogic_model}",
        f"--pragped-lookahead={'exact' if s.pragped_lookahead is None else s.pragped_lookahead}",
        f"--info-gain-weight={s.info_gain_weight:g}",
        f"--learning-starts-round={s.learning_starts_round}",
        "--humans-may-noop" if s.humans_may_noop else "--no-humans-may-noop",
        f"--seed={s.seed}",
        f"--workers={workers}",
        f"--out={out}",
    ]
    return shlex.join(words)


def plan(args: argparse.Namespace) -> Plan:
    """Read and check every option; ``OptionError`` (one line) on the first bad one."""
    try:
        experiment = get_experiment(args.experiment) if args.experiment else custom_experiment()
        overrides = _overrides(args)
        seed = 0 if args.seed is None else _number(args.seed, "--seed", int)
        preset = args.preset
        if args.config_file is not None:
            if "configs" in overrides or args.study is not None:
                raise OptionError("give --config-file alone, without --configs or --study")
            from server.simulation.inputs import read_config_file  # with the study loader, only when used

            domain = get_domain(overrides.get("domain", experiment.domain))
            overrides["given"] = read_config_file(pathlib.Path(args.config_file), domain)
        if args.study is not None:
            if "counts" in overrides or overrides.get("domain", "declutter") != "declutter":
                raise OptionError("--study sets the decluttering layout; give no --counts or --domain")
            from server.simulation.inputs import read_study  # the server's study loader, only when used

            task = read_study(pathlib.Path(args.study), overrides.pop("configs", 100), seed)
            overrides["given"] = task.configurations
            overrides.setdefault("rounds", task.rounds)
            preset = task.preset if preset is None else preset
        settings = settings_for(experiment, preset=preset, seed=seed, **overrides)
        labels = check_settings(settings)
        workers = (os.cpu_count() or 1) if args.workers is None else _number(args.workers, "--workers", int)
        if workers < 1:
            raise OptionError(f"--workers must be at least 1, got {workers}")
        if args.cluster is not None:
            check_cluster(args.cluster)
    except OptionError:
        raise
    except ValueError as error:
        raise OptionError(str(error)) from None
    out = pathlib.Path(args.out or pathlib.Path("icpl-results") / f"{settings.experiment}-{settings.preset}")
    _check_out(out)
    commands = {
        "as typed": _typed_command(args),
        "fully resolved": _resolved_command(settings, out, workers, args.config_file, args.study),
    }
    if args.cluster is not None:
        commands["fully resolved"] += f" --cluster={shlex.quote(args.cluster)}"
    return Plan(
        settings,
        out,
        workers,
        args.cluster,
        not args.quiet,
        labels,
        experiment.figure,
        experiment.claim,
        commands,
    )


def _list_experiments() -> str:
    lines = []
    for e in EXPERIMENTS.values():
        betas = ",".join(format_beta(b) for b in e.betas)
        lambdas = ",".join(f"{lam:g}" for lam in e.lambdas)
        lines.append(f"{e.name:<11} {e.figure}: {e.claim}")
        lines.append(
            f"{'':<11} --domain {e.domain} --robots {','.join(e.robots)} --humans {','.join(e.humans)} "
            f"--betas {betas} --lambdas {lambdas} --configs {e.configs} --rounds {e.rounds}"
            + (f" --robot-betas {','.join(format_beta(b) for b in e.robot_betas)}" if e.robot_betas else "")
        )
    return "\n".join(lines)


def execute(p: Plan) -> float:
    """Run a validated plan, write its outputs and print the final-round table; return wall seconds."""
    s = p.settings
    workers = min(p.workers, s.configs)
    print(
        f"{s.experiment}: {s.configs} configuration(s) x {len(s.robots)} robot(s) x {len(s.humans)} human(s) "
        f"x {len(s.betas)} β x {len(s.robot_betas)} robot β x {len(s.lambdas)} λ x {s.rounds} round(s) "
        f"({s.domain}, preset {s.preset}) on {where(workers, p.cluster)}",
        file=sys.stderr,
    )
    started = time.monotonic()
    bar = ProgressBar(s.configs, sys.stderr, label=s.experiment) if p.progress else None
    with bar or contextlib.nullcontext():
        results = run_all(
            s, configurations(s), workers=p.workers, cluster=p.cluster, on_done=bar.update if bar else None
        )
    summary = summarize(s, results)
    differences = paired_summary(s, results)
    wall = time.monotonic() - started
    run_record = {
        "experiment": s.experiment,
        "figure": p.figure,
        "claim": p.claim,
        "workers": p.workers,
        "cluster": p.cluster,
        "wall_seconds": round(wall, 3),
        "finished_at": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    files = write_results(
        p.out,
        settings=s,
        results=results,
        summary=summary,
        differences=differences,
        labels=p.labels,
        commands=p.commands,
        run=run_record,
    )
    files += write_figures(p.out, s, summary, p.labels, name=p.figure if p.figure != "-" else s.experiment)
    print(final_round_table(s, summary, p.labels))
    table = paired_table(s, differences, p.labels)
    if table:
        print(table)
    print(
        f"played in {format_duration(wall)} ({wall:.1f} s); wrote {len(files)} files to {p.out}",
        file=sys.stderr,
    )
    return wall


def run(args: argparse.Namespace) -> int:
    """Entry point of ``icpl simulate``."""
    if args.list_experiments:
        print(_list_experiments())
        return 0
    try:
        validated = plan(args)
    except OptionError as error:
        print(f"icpl simulate: error: {error}", file=sys.stderr)
        return 2
    try:
        execute(validated)
    except ClusterError as error:
        print(f"icpl simulate: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nicpl simulate: interrupted", file=sys.stderr)
        return 130
    return 0
