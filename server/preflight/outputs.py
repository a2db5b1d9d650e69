"""Write a pre-flight: ``preflight.json`` (every number), ``preflight.md`` and ``preflight.html``.

``preflight.json`` holds every table of ``Preflight`` with its settings, the verdict and the
warnings; ``NaN`` (undefined, e.g. the interval of one value) is written as ``null``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from server.preflight import power as power_module
from server.preflight.check import Preflight
from server.preflight.figures import write_figures
from server.preflight.measures import Interval
from server.preflight.runner import Workers
from server.preflight.sessions import TRAINING_ATTEMPTS
from server.report import document as doc

FORMAT = "icpl-preflight/1"


def _clean(value: Any) -> Any:
    if isinstance(value, float):
        return None if math.isnan(value) else (str(value) if math.isinf(value) else value)
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def record(pre: Preflight) -> dict[str, Any]:
    """The pre-flight as JSON values."""
    data = dataclasses.asdict(pre)
    data["options"]["humans"] = [h.label for h in pre.options.humans]
    data["options"].pop("database_url", None)
    return {"format": FORMAT, "verdict": pre.verdict(), **_clean(data)}


def _ci(i: Interval, digits: int = 1) -> str:
    if i.n == 0:
        return "n/a"
    if math.isnan(i.low):
        return f"{i.mean:.{digits}f}"
    return f"{i.mean:.{digits}f} [{i.low:.{digits}f}, {i.high:.{digits}f}]"


def _pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{100 * x:.0f}%"


def _assumptions(pre: Preflight) -> list[str]:
    o = pre.options
    partners = ", ".join(f"{key} ({robot}, {label})" for key, robot, label in pre.partners)
    return [
        f"Partners as the study file declares them: {partners}; {pre.rounds} rounds each, at most "
        f"{pre.horizon} steps per round; the training tasks first (each repeated until cleared, at "
        f"most {TRAINING_ATTEMPTS} attempts here).",
        f"{o.simulated} simulated participants per simulated human, assigned as the server assigns "
        "people: individual rewards by the study's [rewards] rule from the participant's seed, "
        "Latin-square rows in turn; their blocks, robots, robot seeds and step outcomes from the "
        "server's own functions (server.services.games and server.services.steps).",
        "Simulated humans (study.humans, the paper's section 5): "
        + ", ".join(h.label for h in o.humans)
        + "; each acts as `icpl bots` does, its random choices drawn independently in every block.",
        f"Distinguishability and paired differences: the first {o.compared} participants per human "
        "also play with common random numbers (the same draws with every partner), and every partner "
        "is shown every other partner's games to compare decisions.",
        f"Seed {o.seed}; {o.workers} worker process(es).",
    ]


def _distinguishability(pre: Preflight) -> list[doc.Block]:
    rounds = [f"Δ round {r}" for r in range(1, pre.rounds + 1)]
    rows = []
    for r in pre.pairs:
        same = "yes" if (r.a, r.b) in pre.same else "no"
        rows.append(
            [
                f"{r.a} - {r.b}",
                r.human,
                f"{r.different}/{r.decisions} ({_pct(r.decision_share)})",
                f"{r.games_different}/{r.games} ({_pct(r.game_share)})",
                *(_ci(i) for i in r.difference),
                same,
            ]
        )
    return [
        doc.Heading("Distinguishability of the partners"),
        doc.Paragraph(
            "Decisions: how often one partner, shown the other's game step by step, would have chosen "
            "differently. Games: the games with at least one such decision. Δ: % of optimal with the "
            "first partner minus with the second, within participants (mean [95% CI]). A pair is "
            f"practically the same robot when every Δ's interval, with every human, lies within "
            f"±{pre.margin:g} points ([analysis] smallest_effect)."
        ),
        doc.table(["Pair", "Human", "Decisions differing", "Games differing", *rounds, "Same robot"], rows),
    ]


def _outcomes(pre: Preflight) -> list[doc.Block]:
    rounds = range(1, pre.rounds + 1)
    rows = []
    for human in dict.fromkeys(r.human for r in pre.outcomes):
        for key, _, _ in pre.partners:
            mine = {r.round: r for r in pre.outcomes if r.human == human and r.partner == key}
            rows.append(
                [
                    human,
                    key,
                    *(_ci(mine[r].pct_optimal) for r in rounds),
                    " / ".join(_pct(mine[r].step_limit_rate) for r in rounds),
                    " / ".join(f"{mine[r].mean_steps:.1f}" for r in rounds),
                ]
            )
    training = [
        [t.human, t.task, f"{t.mean_attempts:.2f}", f"{t.not_cleared}/{t.sessions}"] for t in pre.training
    ]
    return [
        doc.Heading("Expected outcomes"),
        doc.Paragraph(
            "% of optimal per partner and round (mean [95% CI] over simulated participants), the share "
            "of rounds that end at the step limit with objects left, and the mean steps per round."
        ),
        doc.table(
            [
                "Human",
                "Partner",
                *(f"Round {r}" for r in rounds),
                "At step limit (by round)",
                "Steps (by round)",
            ],
            rows,
        ),
        doc.table(["Human", "Training task", "Mean attempts", "Never cleared"], training),
    ]


def _time(pre: Preflight, estimate: float | None, limit: float | None) -> list[doc.Block]:
    p = pre.pace
    rows = [
        [
            t.human,
            f"{t.steps_median:.0f} (max {t.steps_max})",
            f"{t.minutes_median:.1f}",
            f"{t.minutes_p90:.1f}",
            f"{t.minutes_max:.1f}",
        ]
        for t in pre.times
    ]
    return [
        doc.Heading("Time"),
        doc.Paragraph(
            f"Pace: {p.step_s:.2f} s per step, {p.likert_item_s:.2f} s per Likert item, {p.question_s:.2f} s "
            f"per final question, reading at {p.reading_wpm:g} words per minute. Source: {p.source}. "
            f"({pre.pace_note}.)"
        ),
        doc.Paragraph(
            f"The study promises {'no estimate' if estimate is None else f'{estimate:g} min'} "
            f"([timing] estimated_minutes); the recruiter's limit is "
            f"{'not set' if limit is None else f'{limit:g} min'} ([timing] time_limit_minutes)."
        ),
        doc.table(
            ["Human", "Steps per session (median)", "Minutes (median)", "90th percentile", "Max"], rows
        ),
    ]


def _power(pre: Preflight) -> list[doc.Block]:
    m = len(pre.contrasts)
    rows = [
        [
            f"{r.a} - {r.b}",
            r.human,
            f"{r.effect:+.1f}",
            "n/a" if math.isnan(r.sd) else f"{r.sd:.1f}",
            f"> {power_module.MAX_PARTICIPANTS}" if r.needed is None else str(r.needed),
            f"{r.power_at_planned:.2f}",
            "> 100" if r.detectable is None else f"{r.detectable:.1f}",
        ]
        for r in pre.power
    ]
    outcome = "averaged over the rounds" if pre.outcome == "mean" else "in the last round"
    return [
        doc.Heading("Power"),
        doc.Bullets(
            (
                "Population model: each simulated human in turn stands for the participants; a virtual "
                "study of N draws N / rows of its simulated participants from each Latin-square row, with "
                f"replacement ({power_module.DRAWS} virtual studies per N).",
                "Between-participant variance: only what the simulation has (each participant's reward "
                "draw, the human model's choice noise, the robots' tie-breaking). People also differ in "
                "strategy and attention, so real differences spread more and these N are lower bounds.",
                f"Outcome: a participant's % of optimal with a partner {outcome} ([analysis] outcome); the "
                "contrast is the within-participant difference.",
                f"Test: two-sided paired t test at alpha / m = {pre.alpha:g} / {m} (Bonferroni, the first "
                "step of Holm's correction over the planned contrasts, so Holm's power is at least this); "
                "a virtual study counts when it rejects in the simulated direction. The report tests the "
                "same contrasts on the mixed model's marginal means, with Holm's correction.",
                f"Target power {pre.target_power:g}; planned N = {pre.options.planned}; N tried in steps of "
                f"whole Latin squares up to {power_module.MAX_PARTICIPANTS}. Detectable effect: the smallest "
                "difference (points, in the simulated direction, with the simulated spread) detected with "
                "the target power at the planned N.",
            )
        ),
        doc.table(
            [
                "Contrast",
                "Human",
                "Simulated Δ",
                "SD of Δ",
                "N needed",
                f"Power at N={pre.options.planned}",
                f"Detectable Δ at N={pre.options.planned}",
            ],
            rows,
        ),
    ]


def _cost(pre: Preflight) -> list[doc.Block]:
    m = pre.machine
    rows = [
        [
            c.partner,
            c.robot,
            str(c.decisions),
            f"{c.mean_ms:.2f}",
            f"{c.median_ms:.2f}",
            f"{c.p95_ms:.2f}",
            f"{c.max_ms:.2f}",
        ]
        for c in pre.cost
    ]
    slowest = max(pre.cost, key=lambda c: c.mean_ms).partner if pre.cost else "n/a"
    average, worst = pre.per_core
    return [
        doc.Heading("Cost of the robots"),
        doc.Paragraph(
            "Every decision of a few simulated sessions recomputed through the server's own "
            "server.services.steps.decide (robot rebuilt from a cold cache and its steps replayed, as a "
            f"worker does), timed on this machine: {m.cores} cores, load average "
            f"{m.load_before[0]:.2f} before and {m.load_after[0]:.2f} after the run. A measurement of "
            "this run, noisy on a shared machine; the HTTP request and the database writes come on top "
            "(docs/scaling.md)."
        ),
        doc.table(["Partner", "Robot", "Decisions", "Mean ms", "Median ms", "95th pct ms", "Max ms"], rows),
        doc.Paragraph(
            f"Slowest partner: {slowest}. At {pre.pace.step_s:.2f} s per step, one core computes the "
            f"robots of about {average:.0f} participants playing at once (about {worst:.0f} if all play "
            "the slowest partner)."
        ),
    ]


def blocks(
    pre: Preflight, figures: list[Path], estimate: float | None, limit: float | None
) -> list[doc.Block]:
    """The page of the pre-flight."""
    m = pre.machine
    return [
        doc.Heading(f"Pre-flight of {pre.study_name} {pre.study_version}", 1),
        doc.Paragraph(pre.verdict()),
        doc.Paragraph(f"Study file sha256 {pre.study_hash}; made {pre.created_at}."),
        doc.Heading("Warnings"),
        doc.Bullets(tuple(f"{f.kind}: {f.text}" for f in pre.findings) or ("none",)),
        doc.Heading("What was simulated"),
        doc.Bullets(tuple(_assumptions(pre))),
        *(doc.Figure(f, f"figures/{f.name}", f.stem) for f in figures),
        *_distinguishability(pre),
        *_outcomes(pre),
        *_time(pre, estimate, limit),
        *_power(pre),
        *_cost(pre),
        doc.Heading("This run"),
        doc.Paragraph(
            f"{m.wall_seconds:.1f} s wall, {m.cpu_seconds:.1f} s of CPU (this process and its workers' "
            f"tasks), {m.workers} worker process(es) on {m.cores} cores; load average "
            f"{m.load_before[0]:.2f} / {m.load_before[1]:.2f} / {m.load_before[2]:.2f} (1, 5, 15 min) "
            "before, "
            f"{m.load_after[0]:.2f} / {m.load_after[1]:.2f} / {m.load_after[2]:.2f} after."
        ),
    ]


def write(
    pre: Preflight,
    folder: Path,
    estimate: float | None,
    limit: float | None,
    workers: Workers | None = None,
) -> list[Path]:
    """Write the figures (drawn on ``workers``), ``preflight.json``, ``.md`` and ``.html`` into ``folder``."""
    figures = write_figures(pre, folder / "figures", workers)
    page = blocks(pre, figures, estimate, limit)
    files = {
        "preflight.json": json.dumps(record(pre), indent=2, ensure_ascii=False) + "\n",
        "preflight.md": doc.markdown(page),
        "preflight.html": doc.html_page(f"Pre-flight of {pre.study_name}", page),
    }
    written = []
    for name, text in files.items():
        path = folder / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return [*written, *figures]
