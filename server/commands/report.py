"""``icpl report``: figures and a page like the paper's Figure 5, from an export bundle."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from server.report.figures import likert_figure, participant_lines_figure, pct_optimal_figure
from server.report.load import load_export
from server.report.page import html_page, markdown

NAME = "report"
HELP = "Turn an export (icpl export --out DIR) into PNG figures and report.md / report.html."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``icpl report``."""
    parser.add_argument("bundle", type=Path, help="the export folder")
    parser.add_argument("--out", type=Path, help="where to write the report (default: BUNDLE/report)")


def run(args: argparse.Namespace) -> int:
    """Read the bundle, draw the figures, write the pages."""
    started = time.monotonic()
    try:
        export = load_export(args.bundle)
    except (OSError, ValueError, KeyError) as error:
        print(f"icpl report: {error}", file=sys.stderr)
        return 2
    out: Path = args.out or args.bundle / "report"
    (out / "figures").mkdir(parents=True, exist_ok=True)
    figures = [
        pct_optimal_figure(export, out / "figures" / "pct_optimal_by_round.png"),
        likert_figure(export, out / "figures" / "likert_by_partner.png"),
        participant_lines_figure(export, out / "figures" / "pct_optimal_per_participant.png"),
    ]
    (out / "report.md").write_text(markdown(export, figures), encoding="utf-8")
    (out / "report.html").write_text(html_page(export, figures), encoding="utf-8")
    print(f"Report of {len(export.participants)} participants in {out} ({time.monotonic() - started:.1f} s)")
    return 0
