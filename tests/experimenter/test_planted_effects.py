"""``icpl report`` on exports built from bots with known effects, and on the empty and one-participant cases.

The study's partners ``a`` and ``b`` are the same robot with the same parameters, ``c`` MaxEnt IRL
(``tests/preflight/studies.py``). No effect lies between ``a`` and ``b``: a bot's games with them
differ only where the rational human or the robot breaks a tie (each block has its own seeds): in
some rounds (a quarter of them in one run), in either direction, usually by a step or two but in
one run by 20.4 points (the server draws every participant's seed, so the games differ from run to
run); so their mean gap is checked, not the largest. Against ``c``
the effect is known from simulation: every simulated participant does better with BaL, by 24 points
on average (sd 21; d about 1.1).

The bots answer the survey by the model of ``server.bots.answers`` with no weight on the score
(``w = 0``), so the Likert effects are exactly the planted shifts: in the main run, ``c`` is liked
1.5 points more (although it scores lower) and ``a`` and ``b`` alike, with a leniency shared by both
items (sd 1) that makes the scale consistent; in the null run, on a server of its own, no partner
is shifted and the items share nothing, so neither partner effects nor a consistent scale lie in
its answers. The bots join one at a time, so each gets the same Latin-square row in every run and,
as their answers ignore the games, the same answers: the Likert statistics are the same in every
run. The null is tested on that run only: in the main one, seed 41 happens to give the
identical partners' fluency item a Wilcoxon p of 0.02 (Holm), a chance event (this model with 24
participants rejects a - b at 0.05 in 2.8% of 400 simulated studies; the test with ties is
conservative). With the default model the answers follow the last round's score, where MaxEnt is
still about 9 points behind: a Friedman test found that at p = 0.03 in a run of 24.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from server.bots.answers import LikertModel
from server.bots.player import BotConfig
from server.bots.runner import run_bots
from server.cli import main
from server.services.experimenter import issue_token
from tests.preflight.studies import planted_study
from tests.server.helpers import REPO, LiveServer, database, live_server

pytestmark = pytest.mark.e2e

BOTS = 24
NULL_BOTS = 12
LIKED = LikertModel(shifts=(("c", 1.5),), performance=0.0, trait_sd=1.0, noise_sd=0.5)
"""The main run's answers: ``c`` liked 1.5 points more, items consistent."""
INDIFFERENT = LikertModel(performance=0.0, trait_sd=0.0, noise_sd=0.5)
"""The null run's answers: no partner preferred, nothing shared by the items."""


@dataclass
class Planted:
    server: LiveServer
    token: str
    empty: Path
    single: Path
    bundle: Path
    preflight_dir: Path


def _export(server: LiveServer, out: Path) -> None:
    env = {**os.environ, "ICPL_DATABASE_URL": server.database_url, "ICPL_STUDY_FILE": str(server.study)}
    command = [sys.executable, "-m", "server.cli", "export", "--out", str(out), "--include-bots"]
    subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True, check=True)


def _report(bundle: Path) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "server.cli", "report", str(bundle)]
    return subprocess.run(command, cwd=REPO, capture_output=True, text=True, check=True)


def _statistics(bundle: Path) -> dict[tuple[str, str], dict[str, str]]:
    with (bundle / "report" / "statistics.csv").open(newline="") as handle:
        return {(row["outcome"], row["term"]): row for row in csv.DictReader(handle)}


@pytest.fixture(scope="module")
def planted(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Planted]:
    folder = Path(tmp_path_factory.mktemp("planted"))
    before = os.environ.get("ICPL_PREFLIGHT_DIR")
    os.environ["ICPL_PREFLIGHT_DIR"] = str(folder / "preflight")
    try:
        with live_server(folder, planted_study()) as server:
            with database(server.database_url) as db, db.write() as session:
                token = issue_token(session, rotate=True)
            assert token is not None
            _export(server, folder / "empty")
            run_bots(server.url, token, 1, 1, BotConfig(seed=40, run="single", likert=LIKED))
            _export(server, folder / "single")
            run_bots(server.url, token, BOTS - 1, 1, BotConfig(seed=41, run="planted", likert=LIKED))
            _export(server, folder / "bundle")
            yield Planted(
                server, token, folder / "empty", folder / "single", folder / "bundle", folder / "preflight"
            )
    finally:
        if before is None:
            os.environ.pop("ICPL_PREFLIGHT_DIR", None)
        else:
            os.environ["ICPL_PREFLIGHT_DIR"] = before


@pytest.fixture(scope="module")
def indifferent(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The export of ``NULL_BOTS`` bots answering by ``INDIFFERENT``, on a server of its own."""
    folder = Path(tmp_path_factory.mktemp("indifferent"))
    with live_server(folder, planted_study()) as server:
        run_bots(
            server.url, server.experimenter, NULL_BOTS, 4, BotConfig(seed=43, run="null", likert=INDIFFERENT)
        )
        _export(server, folder / "bundle")
    return folder / "bundle"


def _likert(stats: dict[tuple[str, str], dict[str, str]], term: str) -> list[dict[str, str]]:
    """The Likert rows of ``term`` (``partner``: Friedman, ``a - b``: Wilcoxon), items and composite."""
    rows = [row for (outcome, t), row in stats.items() if outcome.startswith("Likert ") and t == term]
    assert len(rows) == 3, rows  # fluency, learned, composite
    return rows


def _alpha(stats: dict[tuple[str, str], dict[str, str]], term: str) -> dict[str, str]:
    return next(row for (outcome, t), row in stats.items() if outcome.startswith("composite") and t == term)


def test_the_planted_liking_is_found(planted: Planted):
    _report(planted.bundle)
    stats = _statistics(planted.bundle)
    for row in _likert(stats, "partner"):
        assert float(row["p"]) < 0.001 and float(row["effect"]) > 0.3, row  # Friedman, Kendall's W
    for contrast in ("a - c", "b - c"):
        for row in _likert(stats, contrast):  # c is liked more: the first partner ranks lower
            assert float(row["p_holm"]) < 0.01 and float(row["effect"]) < -0.8, row
    every = _alpha(stats, "every partner")
    assert every["n"] == str(3 * BOTS) and float(every["effect"]) > 0.8 and float(every["ci_low"]) > 0.6


def test_no_likert_effect_is_found_where_none_was_planted(indifferent: Path):
    done = _report(indifferent)
    assert f"Report of {NULL_BOTS} participants ({NULL_BOTS} analysed" in done.stdout
    stats = _statistics(indifferent)
    for row in _likert(stats, "partner"):
        assert float(row["p"]) >= 0.05, row
    for contrast in ("a - b", "a - c", "b - c"):
        for row in _likert(stats, contrast):
            assert float(row["p_holm"]) >= 0.05, row
    every = _alpha(stats, "every partner")  # items that share nothing: no reliability to find
    assert float(every["ci_low"]) < 0 < float(every["ci_high"])


def test_the_bots_games_with_the_identical_partners_differ_only_by_ties(planted: Planted):
    with (planted.bundle / "participants.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == BOTS and all(row["status"] == "completed" for row in rows)
    gaps = [
        float(row[f"a_r{r}_pct_optimal"]) - float(row[f"b_r{r}_pct_optimal"])
        for row in rows
        for r in (1, 2, 3)
    ]
    assert abs(sum(gaps) / len(gaps)) < 1.0
    drops = [float(row["a_mean_pct_optimal"]) - float(row["c_mean_pct_optimal"]) for row in rows]
    assert sum(drops) / len(drops) > 10


def test_the_planted_effect_is_found_and_none_where_none_was_planted(planted: Planted):
    done = _report(planted.bundle)
    assert f"Report of {BOTS} participants ({BOTS} analysed" in done.stdout
    stats = _statistics(planted.bundle)
    for contrast in ("a - c", "b - c"):
        row = stats[("% of optimal", contrast)]
        assert float(row["p_holm"]) < 0.05 and float(row["effect"]) > 10, row
    null = stats[("% of optimal", "a - b")]
    assert abs(float(null["effect"])) < 1.0 and float(null["p_holm"]) >= 0.05
    assert float(stats[("% of optimal", "partner")]["p"]) < 0.05
    composite = next(k for k in stats if k[0].startswith("Likert composite") and k[1] == "partner")
    assert stats[composite]["n"] == str(BOTS) and stats[composite]["effect_name"] == "Kendall's W"
    page = (planted.bundle / "report" / "report.md").read_text()
    for section in (
        "## Analysis plan",
        "## Exclusions",
        "## Task performance",
        "## Likert items",
        "## Notes",
    ):
        assert section in page
    assert "pct_optimal_marginal_means.png" in page
    assert "No small-sample correction (Kenward-Roger or Satterthwaite" in page
    assert f"with n = {BOTS}, a t distribution on {BOTS - 1} d.f. would widen a 95% interval by 6%" in page


def test_an_empty_export_and_a_single_participant_give_clear_reports(planted: Planted):
    empty = _report(planted.empty)
    assert "the bundle holds no participants" in empty.stdout
    assert "The bundle holds no participants" in (planted.empty / "report" / "report.md").read_text()
    single = _report(planted.single)
    assert (
        "Report of 1 participants (1 analysed" in single.stdout and "at least 2 participants" in single.stdout
    )
    assert (planted.single / "report" / "statistics.csv").read_text().startswith("analysis,outcome,term")


def test_the_dashboard_offers_the_last_preflight_of_the_study_in_use(planted: Planted):
    headers = {"Authorization": f"Bearer {planted.token}"}
    with httpx.Client(base_url=planted.server.url, timeout=30) as http:
        assert http.get("/api/experimenter/preflight").status_code == 401
        assert http.get("/api/experimenter/preflight", headers=headers).json()["available"] is False
        missing = http.get("/api/experimenter/preflight.html", headers=headers)
        assert missing.status_code == 200 and "No pre-flight of this study file yet" in missing.text
        code = main(
            [
                "check-study",
                str(planted.server.study),
                "--simulate",
                "6",
                "--humans",
                "optimistic",
                "--workers",
                "1",
                "--quiet",
            ]
        )
        assert code == 0
        summary = http.get("/api/experimenter/preflight", headers=headers).json()
        assert summary["available"] is True and summary["verdict"].startswith("pre-flight of test-study 1")
        assert any(f["kind"] == "same robot" for f in summary["findings"])
        page = http.get("/api/experimenter/preflight.html", headers=headers)
        assert page.status_code == 200 and "Pre-flight of test-study" in page.text
