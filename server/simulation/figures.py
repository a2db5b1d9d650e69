"""PNG figures in the style of the paper's: % of optimal by round, one panel per human model.

Error bars are one standard error over configurations. Figures are drawn on a bare
``matplotlib.figure.Figure`` (the Agg renderer, no pyplot and no display). A run gets one
by-round figure per human ``β``, robot ``β`` and ``λ``; a run over several ``λ`` (Figure 7) or
several ``β`` (Figure 8) also gets the final round plotted against that parameter, per robot ``β``.
"""

from __future__ import annotations

import itertools
import pathlib
from collections.abc import Mapping, Sequence

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from study.experiments import Settings, SummaryRow, format_beta

COLORS = {
    "baisl": "tab:blue",
    "bal": "tab:orange",
    "pragped": "tab:green",
    "maxent": "tab:red",
    "bapl": "tab:purple",
    "wait": "tab:gray",
}


def _panels(settings: Settings, title: str) -> tuple[Figure, list[Axes]]:
    n = len(settings.humans)
    figure = Figure(figsize=(max(4.2 * n, 6.0), 3.9), layout="constrained")
    axes = [figure.add_subplot(1, n, i + 1) for i in range(n)]
    figure.suptitle(title, fontsize=10)
    for ax, human in zip(axes, settings.humans, strict=True):
        ax.set_title(f"{human} human")
        if settings.metric == "optimum":
            ax.set_ylim(0, 105)
        ax.grid(axis="y", alpha=0.3)
    optimum = settings.metric == "optimum"
    axes[0].set_ylabel("% of optimal reward" if optimum else "% of the gap from waiting to optimal")
    return figure, axes


def _pick(summary: Sequence[SummaryRow], **fields: object) -> list[SummaryRow]:
    return [row for row in summary if all(getattr(row, k) == v for k, v in fields.items())]


def _percent(rows: Sequence[SummaryRow]) -> tuple[list[float], list[float]]:
    return [100 * r.mean for r in rows], [100 * (r.sem or 0.0) for r in rows]


_NAMES = {"beta": "human β", "robot_beta": "robot β", "lam": "λ"}


def _describe(cell: Mapping[str, float]) -> str:
    return ", ".join(f"{_NAMES[k]} = {format_beta(v)}" for k, v in cell.items())


def _slug(cell: Mapping[str, float]) -> str:
    words = {"beta": "beta", "robot_beta": "robot-beta", "lam": "lambda"}
    return "_".join(f"{words[k]}-{format_beta(v)}" for k, v in cell.items())


def _title(settings: Settings, figure: str, what: str) -> str:
    return (
        f"{figure}: {settings.domain}, preset {settings.preset}, "
        f"{settings.configs} configuration{'s' if settings.configs > 1 else ''}\n{what}"
    )


def _rounds_figure(
    settings: Settings,
    summary: Sequence[SummaryRow],
    labels: Mapping[str, str],
    cell: Mapping[str, float],
    name: str,
) -> Figure:
    figure, axes = _panels(settings, _title(settings, name, _describe(cell)))
    width = 0.8 / len(settings.robots)
    for ax, human in zip(axes, settings.humans, strict=True):
        for k, robot in enumerate(settings.robots):
            rows = _pick(summary, robot=robot, human=human, **cell)
            means, errors = _percent(rows)
            color = COLORS.get(robot)
            if settings.rounds == 1:
                ax.bar(
                    [k], means, width=0.7, yerr=errors, capsize=4, color=color, label=labels.get(robot, robot)
                )
            else:
                x = [r.round + (k - (len(settings.robots) - 1) / 2) * width * 0.3 for r in rows]
                ax.errorbar(
                    x, means, yerr=errors, marker="o", capsize=3, color=color, label=labels.get(robot, robot)
                )
        if settings.rounds == 1:
            ax.set_xticks(range(len(settings.robots)), [labels.get(r, r) for r in settings.robots])
        else:
            ax.set_xlabel("round")
            ax.set_xticks(range(1, settings.rounds + 1))
    if settings.rounds > 1:
        axes[-1].legend(loc="lower right", fontsize=8)
    return figure


def _sweep_figure(
    settings: Settings,
    summary: Sequence[SummaryRow],
    labels: Mapping[str, str],
    *,
    sweep: str,
    fixed: Mapping[str, float],
    name: str,
) -> Figure:
    values = settings.lambdas if sweep == "lam" else settings.betas
    figure, axes = _panels(
        settings, _title(settings, name, f"final round (round {settings.rounds}), {_describe(fixed)}")
    )
    for ax, human in zip(axes, settings.humans, strict=True):
        for robot in settings.robots:
            rows = [
                row
                for value in values
                for row in _pick(
                    summary, robot=robot, human=human, round=settings.rounds, **{sweep: value}, **fixed
                )
            ]
            means, errors = _percent(rows)
            x = list(range(len(rows)))
            ax.errorbar(
                x,
                means,
                yerr=errors,
                marker="o",
                capsize=3,
                color=COLORS.get(robot),
                label=labels.get(robot, robot),
            )
        ax.set_xticks(range(len(values)), [format_beta(v) for v in values])
        ax.set_xlabel("λ" if sweep == "lam" else "true human β")
    axes[-1].legend(loc="lower right", fontsize=8)
    return figure


def write_figures(
    out: pathlib.Path,
    settings: Settings,
    summary: Sequence[SummaryRow],
    labels: Mapping[str, str],
    *,
    name: str,
) -> list[pathlib.Path]:
    """Draw every figure of the run into ``out``; return the files written.

    ``name`` heads each title (e.g. ``Figure 2``). Files are named by the cell they show, e.g.
    ``rounds_beta-inf_robot-beta-1_lambda-0.9.png``.
    """
    written = []
    for beta, robot_beta, lam in itertools.product(settings.betas, settings.robot_betas, settings.lambdas):
        cell = {"beta": beta, "robot_beta": robot_beta, "lam": lam}
        path = out / f"rounds_{_slug(cell)}.png"
        _rounds_figure(settings, summary, labels, cell, name).savefig(path, dpi=120)
        written.append(path)
    for sweep, values, others in (
        ("lam", settings.lambdas, ("beta", settings.betas)),
        ("beta", settings.betas, ("lam", settings.lambdas)),
    ):
        if len(values) < 2:
            continue
        kind, choices = others
        for value, robot_beta in itertools.product(choices, settings.robot_betas):
            fixed = {kind: value, "robot_beta": robot_beta}
            by = "lambda" if sweep == "lam" else "beta"
            path = out / f"final_by_{by}_{_slug(fixed)}.png"
            _sweep_figure(settings, summary, labels, sweep=sweep, fixed=fixed, name=name).savefig(
                path, dpi=120
            )
            written.append(path)
    return written
