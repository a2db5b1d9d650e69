"""Write a run's results: ``results.json``, ``results.csv``, ``games.csv``, ``paired.csv``, ``command.txt``.

``results.csv`` has one row per robot x human x ``β`` x robot ``β`` x ``λ`` x round with the mean
and standard error of the metric (rounds from 1, ``β`` written ``inf`` or a number, an empty
``sem`` when there is a single configuration), the share of stalled rounds and, for a robot with
an information-gain term, the shares of rounds and of decisions that term changed.
``games.csv`` has one row per configuration x robot x human x ``β`` x robot ``β`` x ``λ`` x round
with the raw team return, the configuration's optimum, the round's length, whether it stalled,
the always-wait baseline's return (``baseline`` metric) and the human and robot values per type.
``paired.csv`` has, for every two robots (each against those listed after it), the mean and
standard error of their differences configuration by configuration in each cell, per round and
over the whole game (``round`` 0), with how many configurations' returns differ.
``results.json`` holds the tables with the settings, the command, the configurations and the wall
time.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

from study.experiments import (
    WHOLE_GAME,
    ConfigurationResult,
    PairedRow,
    Settings,
    SummaryRow,
    format_beta,
    get_domain,
)

METRICS = {
    "optimum": (
        "fraction of optimal per round = max(0, R + c) / (R* + c): R the round's composite team return, "
        "R* the full-information optimum of the configuration, c the domain's metric offset "
        "(0 for decluttering, 100 for Team Space Fortress); a negative return counts as 0"
    ),
    "baseline": (
        "share of the baseline gap per round = (R - B) / (R* - B): R the round's composite team return, "
        "R* the full-information optimum of the configuration, B the return of a robot that always waits "
        "with the same human in the same round (same stream of choices); not clipped, no offset"
    ),
}

SUMMARY_COLUMNS = (
    "robot",
    "human",
    "beta",
    "robot_beta",
    "lambda",
    "round",
    "mean",
    "sem",
    "n",
    "stalled",
    "departed",
    "departures",
)
GAME_COLUMNS = (
    "config",
    "robot",
    "human",
    "beta",
    "robot_beta",
    "lambda",
    "round",
    "return",
    "optimum",
    "fraction",
    "steps",
    "stalled",
    "departures",
    "baseline",
)
PAIRED_COLUMNS = (
    "robot",
    "versus",
    "human",
    "beta",
    "robot_beta",
    "lambda",
    "round",
    "mean",
    "sem",
    "n",
    "differ",
)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)


def _beta_value(beta: float) -> str | float:
    return format_beta(beta) if beta == float("inf") else beta


def summary_record(row: SummaryRow) -> dict[str, Any]:
    """One row of ``results.csv`` / ``results.json``."""
    return {
        "robot": row.robot,
        "human": row.human,
        "beta": _beta_value(row.beta),
        "robot_beta": row.robot_beta,
        "lambda": row.lam,
        "round": row.round,
        "mean": row.mean,
        "sem": row.sem,
        "n": row.n,
        "stalled": row.stalled,
        "departed": row.departed,
        "departures": row.departures,
    }


def paired_record(row: PairedRow) -> dict[str, Any]:
    """One row of ``paired.csv`` / ``results.json`` (``round`` 0: the whole game)."""
    return {
        "robot": row.robot,
        "versus": row.versus,
        "human": row.human,
        "beta": _beta_value(row.beta),
        "robot_beta": row.robot_beta,
        "lambda": row.lam,
        "round": row.round,
        "mean": row.mean,
        "sem": row.sem,
        "n": row.n,
        "differ": row.differ,
    }


def settings_record(settings: Settings) -> dict[str, Any]:
    """The settings as JSON values (``β`` as ``inf`` or a number, given configurations as objects)."""
    record = dataclasses.asdict(settings)
    record["betas"] = [_beta_value(b) for b in settings.betas]
    record["robot_betas"] = list(settings.robot_betas)
    record["given"] = [dataclasses.asdict(c) for c in settings.given]
    return record


def _cells(record: Mapping[str, Any]) -> list[Any]:
    """A record's values in column order, both ``β`` written as ``format_beta`` writes them."""
    return [
        format_beta(float(value)) if key in ("beta", "robot_beta") else value for key, value in record.items()
    ]


def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def _write_csv(path: pathlib.Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows([_csv_cell(v) for v in row] for row in rows)


def write_results(
    out: pathlib.Path,
    *,
    settings: Settings,
    results: Sequence[ConfigurationResult],
    summary: Sequence[SummaryRow],
    differences: Sequence[PairedRow],
    labels: Mapping[str, str],
    commands: Mapping[str, str],
    run: Mapping[str, Any],
) -> list[pathlib.Path]:
    """Write the tables and the record of the run into ``out``; return the files written.

    ``commands`` holds the command as typed and fully resolved; ``run`` adds facts about the
    run (workers, wall time, the experiment's claim) to ``results.json``.
    """
    type_names = [_slug(t) for t in get_domain(settings.domain).type_names]
    summary_path = out / "results.csv"
    _write_csv(summary_path, SUMMARY_COLUMNS, [_cells(summary_record(r)) for r in summary])
    paired_path = out / "paired.csv"
    _write_csv(paired_path, PAIRED_COLUMNS, [_cells(paired_record(r)) for r in differences])
    games_path = out / "games.csv"
    header = (*GAME_COLUMNS, *(f"human_{t}" for t in type_names), *(f"robot_{t}" for t in type_names))
    _write_csv(
        games_path,
        header,
        [
            (
                *(
                    g.config,
                    g.robot,
                    g.human,
                    format_beta(g.beta),
                    format_beta(g.robot_beta),
                    g.lam,
                    g.round,
                    g.team_return,
                    g.optimum,
                    g.fraction,
                    g.steps,
                    int(g.stalled),
                    g.departures,
                    g.baseline,
                ),
                *result.human_values,
                *result.robot_values,
            )
            for result in results
            for g in result.rows
        ],
    )
    command_path = out / "command.txt"
    command_path.write_text("".join(f"# {kind}\n{line}\n" for kind, line in commands.items()))
    record = {
        **run,
        "command": dict(commands),
        "settings": settings_record(settings),
        "labels": dict(labels),
        "metric": METRICS[settings.metric],
        "summary": [summary_record(r) for r in summary],
        "paired": [paired_record(r) for r in differences],
        "configurations": [
            {
                "config": result.index,
                "human_values": list(result.human_values),
                "robot_values": list(result.robot_values),
                "optimum": result.rows[0].optimum if result.rows else None,
            }
            for result in results
        ],
    }
    json_path = out / "results.json"
    json_path.write_text(json.dumps(record, indent=2) + "\n")
    return [json_path, summary_path, games_path, paired_path, command_path]


def final_round_table(settings: Settings, summary: Sequence[SummaryRow], labels: Mapping[str, str]) -> str:
    """The final round's metric in % (mean ± standard error), a block per human ``β``, robot ``β``, ``λ``.

    A single configuration has no standard error; its cells show the mean alone.
    """
    final = {
        (r.robot, r.human, r.beta, r.robot_beta, r.lam): r for r in summary if r.round == settings.rounds
    }
    width = max(len(labels.get(r, r)) for r in settings.robots)
    what = "% of optimal" if settings.metric == "optimum" else "% of the gap from always waiting to optimal"
    lines = []
    for beta, robot_beta, lam in itertools.product(settings.betas, settings.robot_betas, settings.lambdas):
        lines.append(
            f"round {settings.rounds}, human β = {format_beta(beta)}, robot β = {format_beta(robot_beta)}, "
            f"λ = {lam:g}: {what}"
        )
        lines.append(" " * width + "".join(f"  {h:>16}" for h in settings.humans))
        for robot in settings.robots:
            cells = []
            for human in settings.humans:
                row = final.get((robot, human, beta, robot_beta, lam))
                if row is None:
                    text = "-"
                else:
                    text = f"{100 * row.mean:.1f}" + ("" if row.sem is None else f" ± {100 * row.sem:.1f}")
                cells.append(f"  {text:>16}")
            lines.append(f"{labels.get(robot, robot):<{width}}" + "".join(cells))
    return "\n".join(lines)


def paired_table(settings: Settings, differences: Sequence[PairedRow], labels: Mapping[str, str]) -> str:
    """The first robot against each other robot: paired differences in points of the metric's %.

    Mean ± standard error over configurations in round 1, the final round and the whole game,
    one line per human, ``β``, robot ``β`` and ``λ``, with how many configurations' returns differ.
    """
    if len(settings.robots) < 2:
        return ""
    first = settings.robots[0]
    shown = (1, settings.rounds, WHOLE_GAME) if settings.rounds > 1 else (1,)
    rows = {
        (p.versus, p.human, p.beta, p.robot_beta, p.lam, p.round): p for p in differences if p.robot == first
    }
    names = {1: "round 1", settings.rounds: f"round {settings.rounds}", WHOLE_GAME: "whole game"}
    lines = [f"paired {labels.get(first, first)} - other robot, points of % (games that differ)"]
    for versus in settings.robots[1:]:
        cells_of = itertools.product(settings.humans, settings.betas, settings.robot_betas, settings.lambdas)
        for human, beta, robot_beta, lam in cells_of:
            cells = []
            for r in shown:
                p = rows.get((versus, human, beta, robot_beta, lam, r))
                if p is None:
                    continue
                sem = "" if p.sem is None else f" ± {100 * p.sem:.1f}"
                cells.append(f"{names[r]} {100 * p.mean:+.1f}{sem} ({p.differ}/{p.n})")
            label = f"- {labels.get(versus, versus)}, {human} β={format_beta(beta)}"
            if len(settings.robot_betas) > 1:
                label += f" robot β={format_beta(robot_beta)}"
            if len(settings.lambdas) > 1:
                label += f" λ={lam:g}"
            lines.append(f"{label:<32}" + "; ".join(cells))
    return "\n".join(lines)
