"""The pre-flight's PNG figures (matplotlib ``Figure``, Agg; no pyplot state, no display).

Every error bar is the 95% confidence interval of a mean over simulated participants, and every
panel says how many there were.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from server.preflight.check import Preflight
from server.preflight.measures import Interval
from server.preflight.runner import Workers

DPI = 110


def _grid(n: int, title: str, width: float = 4.0) -> tuple[Figure, list[Axes]]:
    columns = min(3, n)
    rows = math.ceil(n / columns)
    figure = Figure(figsize=(width * columns, 3.3 * rows + 0.6), layout="constrained")
    axes = [figure.add_subplot(rows, columns, i + 1) for i in range(n)]
    figure.suptitle(title, fontsize=10)
    return figure, axes


def _bars(interval: Interval) -> tuple[float, float]:
    if math.isnan(interval.low):
        return 0.0, 0.0
    return interval.mean - interval.low, interval.high - interval.mean


def outcomes_figure(pre: Preflight, path: Path) -> Path:
    """The study's Figure 5 as predicted: % of optimal by round per partner, one panel per human."""
    humans = list(dict.fromkeys(r.human for r in pre.outcomes))
    figure, axes = _grid(
        len(humans), f"Expected % of optimal by round ({pre.study_name} {pre.study_version})"
    )
    rounds = list(range(1, pre.rounds + 1))
    for ax, human in zip(axes, humans, strict=True):
        for k, (key, _, label) in enumerate(pre.partners):
            rows = [r for r in pre.outcomes if r.human == human and r.partner == key]
            offset = (k - (len(pre.partners) - 1) / 2) * 0.05
            lows, highs = zip(*(_bars(r.pct_optimal) for r in rows), strict=True)
            ax.errorbar(
                [r.round + offset for r in rows],
                [r.pct_optimal.mean for r in rows],
                yerr=[lows, highs],
                marker="o",
                capsize=3,
                label=f"{key} ({label})",
            )
        n = max((r.pct_optimal.n for r in pre.outcomes if r.human == human), default=0)
        ax.set_title(f"{human} human (n={n} simulated)", fontsize=9)
        ax.set_xticks(rounds)
        ax.set_ylim(0, 105)
        ax.set_xlabel("round")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("% of optimal (mean, 95% CI)")
    axes[-1].legend(fontsize=7, loc="lower right")
    figure.savefig(path, dpi=DPI)
    return path


def differences_figure(pre: Preflight, path: Path) -> Path:
    """Per pair of partners: the paired difference of % of optimal by round, one line per human."""
    pairs = list(dict.fromkeys((r.a, r.b) for r in pre.pairs))
    margin = pre.margin
    figure, axes = _grid(len(pairs), "Paired difference of % of optimal (common random numbers; 95% CI)")
    for ax, (a, b) in zip(axes, pairs, strict=True):
        rows = [r for r in pre.pairs if (r.a, r.b) == (a, b)]
        ax.axhspan(-margin, margin, color="0.9", label=f"±{margin:g} (smallest effect)")
        for k, row in enumerate(rows):
            offset = (k - (len(rows) - 1) / 2) * 0.04
            lows, highs = zip(*(_bars(i) for i in row.difference), strict=True)
            ax.errorbar(
                [r + 1 + offset for r in range(len(row.difference))],
                [i.mean for i in row.difference],
                yerr=[lows, highs],
                marker="o",
                capsize=2,
                linewidth=1,
                label=row.human,
            )
        n = max((i.n for row in rows for i in row.difference), default=0)
        ax.set_title(f"{a} - {b} (n={n} simulated)", fontsize=9)
        ax.axhline(0, color="0.4", linewidth=0.8)
        ax.set_xticks(range(1, pre.rounds + 1))
        ax.set_xlabel("round")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("difference (points)")
    axes[-1].legend(fontsize=6, loc="best")
    figure.savefig(path, dpi=DPI)
    return path


def power_figure(pre: Preflight, path: Path) -> Path:
    """Per planned contrast: power against the number of participants, one line per human."""
    contrasts = list(pre.contrasts)
    figure, axes = _grid(len(contrasts), f"Power of the planned contrasts (target {pre.target_power:g})")
    for ax, (a, b) in zip(axes, contrasts, strict=True):
        for row in (r for r in pre.power if (r.a, r.b) == (a, b)):
            sizes, values = zip(*row.curve, strict=True)
            ax.plot(sizes, values, linewidth=1.2, label=row.human)
        ax.axhline(pre.target_power, color="0.3", linestyle="--", linewidth=0.8)
        ax.axvline(pre.options.planned, color="0.3", linestyle=":", linewidth=0.8)
        ax.set_title(f"{a} - {b}", fontsize=9)
        ax.set_ylim(0, 1.02)
        ax.set_xscale("log")
        ax.set_xlabel("participants")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("power")
    axes[-1].legend(fontsize=6, loc="lower right")
    figure.savefig(path, dpi=DPI)
    return path


FIGURES: tuple[tuple[str, Callable[[Preflight, Path], Path]], ...] = (
    ("expected_outcomes.png", outcomes_figure),
    ("paired_differences.png", differences_figure),
    ("power.png", power_figure),
)
"""Every figure: its file name and the function that draws it."""


def write_figures(pre: Preflight, folder: Path, workers: Workers | None = None) -> list[Path]:
    """Every figure into ``folder``, each drawn on one of ``workers`` (here when ``None``)."""
    folder.mkdir(parents=True, exist_ok=True)
    if workers is None:
        return [draw(pre, folder / name) for name, draw in FIGURES]
    drawn = [workers.submit(draw, pre, folder / name) for name, draw in FIGURES]
    return [future.result() for future in drawn]
