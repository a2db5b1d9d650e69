"""The report page: the analysis plan, exclusions, the inference, the descriptive tables and figures.

Built as ``server.report.document`` blocks and written both as ``report.md`` and as one
self-contained ``report.html``; every statistic is also in ``statistics.csv``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path

from scipy import stats

from server.report import document as doc
from server.report.inference import ANALYSED, Inference, Statistic
from server.report.load import Export
from server.report.stats import Summary, likert_by_partner, pct_optimal_by_round

STATISTIC_COLUMNS = tuple(f.name for f in dataclasses.fields(Statistic))


def _cell(summary: Summary, digits: int) -> str:
    if summary.n == 0:
        return "n/a"
    half = (
        ""
        if math.isnan(summary.half)
        else f" [{summary.mean - summary.half:.{digits}f}, {summary.mean + summary.half:.{digits}f}]"
    )
    return f"{summary.mean:.{digits}f}{half} (n={summary.n})"


def _f(value: float | None, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return f"{value:.{digits}f}"


def _p(value: float | None) -> str:
    if value is None or math.isnan(value):
        return "n/a"
    return "< 0.001" if value < 0.001 else f"{value:.3f}"


def _descriptive(export: Export) -> list[doc.Block]:
    by_round = pct_optimal_by_round(export)
    rounds = [f"Round {r}" for r in range(1, export.rounds + 1)]
    by_item = likert_by_partner(export)
    people = [
        [
            str(row.get("participant")),
            str(row.get("status")),
            " → ".join(str(v) for k, v in row.items() if k.startswith("order_") and v),
            *(
                "n/a" if not isinstance(v := row.get(f"{p.key}_mean_pct_optimal"), float) else f"{v:.1f}"
                for p in export.partners
            ),
        ]
        for row in export.participants
    ]
    return [
        doc.Heading("Descriptive tables (every participant of the bundle)"),
        doc.Paragraph("% of optimal reward by round (mean [95% CI], n)"),
        doc.table(
            ["Partner", *rounds],
            [[p.title, *(_cell(s, 1) for s in by_round[p.key])] for p in export.partners],
        ),
        doc.Paragraph(f"Likert items per partner (1 to {export.likert_scale}; mean [95% CI], n)"),
        doc.table(
            ["Item", *(p.title for p in export.partners)],
            [
                [f"{key}: {text}", *(_cell(by_item[key][p.key], 2) for p in export.partners)]
                for key, text in export.likert
            ],
        ),
        doc.Paragraph("Per participant: mean % of optimal per partner"),
        doc.table(["Participant", "Status", "Order", *(f"{p.key} mean %" for p in export.partners)], people),
    ]


def _small_sample(n: int) -> str:
    """Which degrees of freedom the mixed model's tests use, why, and what that costs with ``n`` people."""
    text = (
        "No small-sample correction (Kenward-Roger or Satterthwaite degrees of freedom): statsmodels "
        "implements neither, and this report uses no hand-written one. Partner, round, their "
        "interaction, position and the planned contrasts all vary within participants, so the "
        "random intercept cancels from them and a correction would give about the residual degrees "
        "of freedom, which are many: z and chi-square are close there. The marginal means themselves "
        "carry the between-participant variance, whose degrees of freedom are near n - 1, so their "
        "z intervals are too narrow with few participants."
    )
    if n < 2:
        return text
    widen = stats.t.ppf(0.975, n - 1) / stats.norm.ppf(0.975) - 1
    return (
        f"{text} For scale: with n = {n}, a t distribution on {n - 1} d.f. would widen a 95% interval "
        f"by {100 * widen:.0f}%. Before claiming a borderline effect, refit the exported data with a "
        "Kenward-Roger or Satterthwaite correction (R: lmerTest or pbkrtest)."
    )


def _plan(export: Export, inference: Inference) -> list[doc.Block]:
    d = export.definition
    contrasts = ", ".join(f"{a} - {b}" for a, b in d.planned_contrasts())
    outcome = "averaged over the rounds" if d.analysis.outcome == "mean" else "in the last round"
    return [
        doc.Heading("Analysis plan (the study file's [analysis], fixed before the data)"),
        doc.Bullets(
            (
                f"Participants analysed: {ANALYSED} ({len(inference.analysed)} of "
                f"{len(export.participants)} in "
                "the bundle); the others are listed under Exclusions with the reason.",
                f"alpha = {d.analysis.alpha:g}, two-sided; planned contrasts: {contrasts}, Holm-corrected.",
                "Task performance: linear mixed model of % of optimal per round, partner x round as fixed "
                "effects plus the partner's position in the participant's order (order effects), a random "
                "intercept per participant (statsmodels MixedLM, REML). Assumes normal residuals and random "
                "intercepts with one variance for every partner and round; % of optimal is bounded (0 to "
                "100) "
                "and often at its ceiling, so check the residuals when they matter. Joint tests: Wald "
                "chi-square of the estimated marginal means (df = the term's number of constraints); "
                "contrasts and intervals: z, i.e. infinite denominator degrees of freedom, as statsmodels "
                "reports them.",
                _small_sample(len(inference.analysed)),
                f"Planned contrasts of performance: the partners' marginal means {outcome} "
                "([analysis] outcome), with the difference in points and d = difference / total SD.",
                "Likert items (ordinal): Friedman test over the partners per item and for the composite "
                f"(mean of {', '.join(d.composite_items())}), Kendall's W as its effect size; for each "
                "planned "
                "contrast a Wilcoxon signed-rank test (normal approximation with tie and continuity "
                "corrections, as R's wilcox.test(exact = FALSE)) with the rank-biserial correlation, "
                "Holm-corrected "
                "within the item. Both need participants with every answer (complete blocks); the Wilcoxon "
                "test drops zero differences. Cronbach's alpha of the composite per partner and over all "
                "partners, with its 95% interval (pingouin).",
            )
        ),
    ]


def _exclusions(inference: Inference) -> list[doc.Block]:
    rows = [[e.participant, e.status, e.reason] for e in inference.exclusions]
    return [
        doc.Heading("Exclusions"),
        doc.table(["Participant", "Status", "Why not analysed"], rows) if rows else doc.Paragraph("None."),
    ]


def _stats_table(stats: list[Statistic], header: list[str], cells: list[str]) -> doc.Table:
    def value(s: Statistic, cell: str) -> str:
        return {
            "term": s.term,
            "outcome": s.outcome,
            "statistic": _f(s.statistic),
            "df": _f(s.df, 0),
            "p": _p(s.p),
            "p_holm": _p(s.p_holm),
            "effect": f"{s.effect_name} {_f(s.effect)}" if s.effect_name else "",
            "ci": "n/a" if s.ci_low is None else f"[{_f(s.ci_low)}, {_f(s.ci_high)}]",
            "n": "n/a" if s.n is None else str(s.n),
            "note": s.note,
        }[cell]

    return doc.table(header, [[value(s, c) for c in cells] for s in stats])


def _inference(export: Export, inference: Inference) -> list[doc.Block]:
    stats = inference.statistics
    perf = [s for s in stats if s.analysis == "performance"]
    joint = [s for s in perf if s.method.startswith("linear mixed model")]
    planned = [s for s in perf if s.method.startswith("planned contrast")]
    variance = [s for s in perf if s.effect_name in ("variance", "ICC")]
    emm = {s.term: s for s in perf if s.term.startswith("EMM ")}
    rounds = range(1, export.rounds + 1)

    def emm_cell(term: str) -> str:
        s = emm.get(term)
        return "n/a" if s is None else f"{_f(s.effect, 1)} [{_f(s.ci_low, 1)}, {_f(s.ci_high, 1)}]"

    friedman = [s for s in stats if s.analysis == "likert" and s.term == "partner"]
    posthoc = [s for s in stats if s.analysis == "likert" and s.term != "partner"]
    reliability = [s for s in stats if s.analysis == "reliability"]
    blocks: list[doc.Block] = [doc.Heading("Task performance: % of optimal")]
    if joint:
        blocks += [
            doc.Paragraph("Joint tests of the mixed model (Wald chi-square of the marginal means)"),
            _stats_table(
                joint, ["Term", "Chi-square", "df", "p", "n"], ["term", "statistic", "df", "p", "n"]
            ),
            doc.Paragraph("Estimated marginal means (95% CI): over the rounds, and per round"),
            doc.table(
                ["Partner", "All rounds", *(f"Round {r}" for r in rounds)],
                [
                    [p.title, emm_cell(f"EMM {p.key}"), *(emm_cell(f"EMM {p.key} round {r}") for r in rounds)]
                    for p in export.partners
                ],
            ),
            doc.Paragraph(f"Planned contrasts (alpha = {inference.alpha:g}, Holm)"),
            _stats_table(
                planned,
                ["Contrast", "Outcome", "z", "p", "p (Holm)", "Effect", "95% CI", "n", "Note"],
                ["term", "outcome", "statistic", "p", "p_holm", "effect", "ci", "n", "note"],
            ),
            _stats_table(variance, ["Component", "Estimate", "n"], ["term", "effect", "n"]),
        ]
    else:
        blocks.append(doc.Paragraph("Not computed (see the notes)."))
    blocks.append(doc.Heading("Likert items"))
    if friedman:
        blocks += [
            doc.Paragraph("Friedman tests over the partners"),
            _stats_table(
                friedman,
                ["Item", "Chi-square", "df", "p", "Effect", "n"],
                ["outcome", "statistic", "df", "p", "effect", "n"],
            ),
            doc.Paragraph("Wilcoxon signed-rank tests of the planned contrasts (Holm within each item)"),
            _stats_table(
                posthoc,
                ["Item", "Contrast", "W", "p", "p (Holm)", "Effect", "n", "Note"],
                ["outcome", "term", "statistic", "p", "p_holm", "effect", "n", "note"],
            ),
        ]
    else:
        blocks.append(doc.Paragraph("Not computed (see the notes)."))
    if reliability:
        blocks += [
            doc.Paragraph("Reliability of the composite"),
            _stats_table(
                reliability,
                ["Scale", "Answers from", "Effect", "95% CI", "n"],
                ["outcome", "term", "effect", "ci", "n"],
            ),
        ]
    blocks += [doc.Heading("Notes"), doc.Bullets(tuple(inference.notes) or ("none",))]
    return blocks


def _studies(export: Export) -> list[str]:
    studies = export.manifest.get("studies")
    entries = studies if isinstance(studies, list) else []
    return [f"{e['name']} {e['version']} ({e['file']}, sha256 {e['sha256']})" for e in entries]


def blocks(export: Export, inference: Inference, figures: list[Path]) -> list[doc.Block]:
    """The whole report."""
    bots = sum(1 for row in inference.analysed if row.get("is_bot") == 1.0)
    summary = (
        f"{len(export.participants)} participants, exported {export.manifest.get('created_at')} "
        f"(selection: {export.manifest.get('selection')}); {len(inference.analysed)} analysed"
        + (f", of whom {bots} are bots (a dry run)" if bots else "")
        + "."
    )
    if not export.participants:
        summary += " The bundle holds no participants: there is nothing to analyse yet."
    return [
        doc.Heading("Study report", 1),
        doc.Paragraph(summary),
        doc.Bullets(tuple(f"Study: {s}" for s in _studies(export))),
        *_plan(export, inference),
        *_exclusions(inference),
        *(doc.Figure(f, f"figures/{f.name}", f.stem) for f in figures),
        *_inference(export, inference),
        *_descriptive(export),
    ]


def statistics_csv(inference: Inference) -> str:
    """Every statistic of the report, one per row."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\r\n")
    writer.writerow(STATISTIC_COLUMNS)
    for s in inference.statistics:
        writer.writerow(
            [
                "" if (v := getattr(s, c)) is None else (repr(v) if isinstance(v, float) else v)
                for c in STATISTIC_COLUMNS
            ]
        )
    return out.getvalue()
