"""The report page: the figures and their tables, as Markdown and as a self-contained HTML file."""

from __future__ import annotations

import html
import math
from pathlib import Path

from server.report.load import Export
from server.report.stats import Summary, likert_by_partner, pct_optimal_by_round

Table = tuple[list[str], list[list[str]]]


def _cell(summary: Summary, digits: int) -> str:
    if summary.n == 0:
        return "n/a"
    se = "" if math.isnan(summary.se) else f" ± {summary.se:.{digits}f}"
    return f"{summary.mean:.{digits}f}{se} (n={summary.n})"


def _tables(export: Export) -> list[tuple[str, Table]]:
    by_round = pct_optimal_by_round(export)
    rounds = [f"Round {r}" for r in range(1, export.rounds + 1)]
    performance = (
        ["Partner", *rounds],
        [[p.title, *(_cell(s, 1) for s in by_round[p.key])] for p in export.partners],
    )
    by_item = likert_by_partner(export)
    fluency = (
        ["Item", *(p.title for p in export.partners)],
        [
            [f"{key}: {text}", *(_cell(by_item[key][p.key], 2) for p in export.partners)]
            for key, text in export.likert
        ],
    )
    people = (
        ["Participant", "Status", "Order", *(f"{p.key} mean %" for p in export.partners)],
        [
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
        ],
    )
    return [
        ("% of optimal reward by round (mean ± standard error)", performance),
        (f"Likert items per partner (1 to {export.likert_scale}; mean ± standard error)", fluency),
        ("Per participant: mean % of optimal per partner", people),
    ]


def _studies(export: Export) -> list[str]:
    studies = export.manifest.get("studies")
    entries = studies if isinstance(studies, list) else []
    return [f"{e['name']} {e['version']} ({e['file']}, sha256 {e['sha256']})" for e in entries]


def _md_escape(text: str) -> str:
    return text.replace("|", "/").replace("\n", " ")


def markdown(export: Export, figures: list[Path]) -> str:
    """The report as Markdown."""
    lines = [
        "# Study report",
        "",
        f"{len(export.participants)} participants, exported {export.manifest.get('created_at')} "
        f"(selection: {export.manifest.get('selection')}).",
        "",
        *(f"- Study: {s}" for s in _studies(export)),
        "",
        *(f"![{f.stem}](figures/{f.name})" for f in figures),
        "",
    ]
    for title, (header, rows) in _tables(export):
        lines += [
            f"## {title}",
            "",
            "| " + " | ".join(map(_md_escape, header)) + " |",
            "|" + "---|" * len(header),
        ]
        lines += ["| " + " | ".join(map(_md_escape, row)) + " |" for row in rows]
        lines.append("")
    return "\n".join(lines)


def html_page(export: Export, figures: list[Path]) -> str:
    """The report as one HTML page (every text escaped; the figures beside it in ``figures/``)."""
    e = html.escape
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'><title>Study report</title>",
        "<style>body{font-family:system-ui,sans-serif;margin:2rem;max-width:70rem}"
        "table{border-collapse:collapse;margin:0 0 2rem}td,th{border:1px solid #bbb;padding:.3rem .6rem;"
        "text-align:left}img{max-width:100%;display:block;margin:1rem 0}</style></head><body>",
        "<h1>Study report</h1>",
        f"<p>{len(export.participants)} participants, exported {e(str(export.manifest.get('created_at')))}"
        f" (selection: {e(str(export.manifest.get('selection')))}).</p><ul>",
        *(f"<li>Study: {e(s)}</li>" for s in _studies(export)),
        "</ul>",
        *(f"<img src='figures/{e(f.name)}' alt='{e(f.stem)}'>" for f in figures),
    ]
    for title, (header, rows) in _tables(export):
        parts.append(f"<h2>{e(title)}</h2><table><thead><tr>")
        parts += [f"<th>{e(h)}</th>" for h in header]
        parts.append("</tr></thead><tbody>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in rows]
        parts.append("</tbody></table>")
    parts.append("</body></html>")
    return "\n".join(parts)
