"""``icpl check-study`` end to end: the files it writes, what it finds on planted partners, the verdict."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from server.cli import main
from server.definition.loader import load_study
from server.preflight.store import last, serve_line
from tests.preflight.studies import planted_study
from tests.server.helpers import REPO, write_study

PNG = b"\x89PNG\r\n\x1a\n"


def _check(tmp_path: Path, *options: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "ICPL_PREFLIGHT_DIR": str(tmp_path / "kept")}
    command = [sys.executable, "-m", "server.cli", "check-study", *options]
    return subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True)


@pytest.fixture(scope="module")
def checked(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, subprocess.CompletedProcess[str]]:
    folder = tmp_path_factory.mktemp("preflight")
    study = write_study(folder, planted_study(), "planted.toml")
    done = _check(
        folder,
        str(study),
        "--simulate",
        "6",
        "--humans",
        "optimistic",
        "--workers",
        "1",
        "--out",
        str(folder / "out"),
    )
    return folder, study, done


def test_it_writes_the_pages_the_record_and_the_figures(checked):
    folder, _, done = checked
    assert done.returncode == 0, done.stderr
    out = folder / "out"
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "expected_outcomes.png",
        "paired_differences.png",
        "power.png",
    ]
    assert all(p.read_bytes().startswith(PNG) for p in (out / "figures").iterdir())
    record = json.loads((out / "preflight.json").read_text())
    assert record["format"] == "icpl-preflight/1"
    assert record["options"]["simulated"] == 6 and record["options"]["humans"] == [
        "optimistic β=inf",
        "optimistic β=1",
    ]
    page = (out / "preflight.md").read_text()
    for section in (
        "## Warnings",
        "## Distinguishability",
        "## Expected outcomes",
        "## Time",
        "## Power",
        "## Cost of the robots",
        "## This run",
    ):
        assert section in page
    assert "data:image/png;base64," in (out / "preflight.html").read_text()
    assert "sessions  elapsed" in done.stderr and "sessions  elapsed" not in done.stdout


def test_the_same_robot_is_named_and_the_handicapped_one_is_not(checked):
    folder, _, _ = checked
    record = json.loads((folder / "out" / "preflight.json").read_text())
    assert record["same"] == [["a", "b"]]
    same = [f["text"] for f in record["findings"] if f["kind"] == "same robot"]
    assert len(same) == 1 and same[0].startswith("a and b are practically the same robot")
    assert "0 of" in same[0]
    rows = {(r["a"], r["b"], r["human"]): r for r in record["pairs"]}
    assert rows[("a", "c", "optimistic β=inf")]["different"] > 0
    outcomes = {(r["partner"], r["human"], r["round"]): r["pct_optimal"]["mean"] for r in record["outcomes"]}
    assert outcomes[("a", "optimistic β=inf", 1)] > outcomes[("c", "optimistic β=inf", 1)] + 10


def test_the_cost_is_measured_per_partner_and_the_time_against_the_study(checked):
    folder, _, _ = checked
    record = json.loads((folder / "out" / "preflight.json").read_text())
    assert [c["partner"] for c in record["cost"]] == ["a", "b", "c"]
    assert all(c["decisions"] > 0 and c["max_ms"] >= c["median_ms"] > 0 for c in record["cost"])
    assert any(
        f["kind"] == "time" and "no [timing] estimated_minutes" in f["text"] for f in record["findings"]
    )
    assert record["pace"]["source"].startswith("default: the bots' mean response times")


def test_serve_and_the_dashboard_find_it_by_the_study_hash(checked):
    folder, study, done = checked
    loaded = load_study(study)
    kept = last(folder / "kept", loaded.hash)
    assert kept is not None and kept["verdict"] == done.stdout.splitlines()[0]
    assert serve_line(folder / "kept", loaded.hash, study) == (
        f"Pre-flight: {kept['verdict']}; first: {kept['findings'][0]['kind']}: {kept['findings'][0]['text']}"
    )
    edited = write_study(folder, planted_study() + "\n# edited\n", "edited.toml")
    assert "none for this study file" in serve_line(folder / "kept", load_study(edited).hash, edited)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--participants", "1"], "--participants must be at least 2"),
        (["--simulate", "0"], "--simulate must be at least 2"),
        (["--humans", "grumpy"], "unknown human model 'grumpy'"),
        (["--workers", "0"], "--workers must be at least 1"),
    ],
)
def test_bad_options_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], options: list[str], message: str
):
    study = write_study(tmp_path, planted_study(), "planted.toml")
    assert main(["check-study", str(study), "--out", str(tmp_path / "out"), *options]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_a_missing_study_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    assert main(["check-study", str(tmp_path / "nope.toml")]) == 2
    assert "cannot be read" in capsys.readouterr().err


MEASURED = ("created_at", "verdict", "cost", "per_core", "machine")
"""What differs between two runs of the same pre-flight: when it ran, and what it timed there."""


def test_two_workers_find_what_one_finds(checked, tmp_path: Path):
    """One pool plays the sessions, times the decisions and draws the figures; the power comes per
    human as its sessions finish. None of it may change a number."""
    folder, study, _ = checked
    options = ("--simulate", "6", "--humans", "optimistic", "--out", str(tmp_path / "out"))
    done = _check(tmp_path, str(study), *options, "--workers", "2")
    assert done.returncode == 0, done.stderr
    one = json.loads((folder / "out" / "preflight.json").read_text())
    two = json.loads((tmp_path / "out" / "preflight.json").read_text())
    assert (
        two["machine"]["workers"] == two["options"].pop("workers") == 2 and one["options"].pop("workers") == 1
    )
    assert two["machine"]["cpu_seconds"] > 0
    assert {k: v for k, v in two.items() if k not in MEASURED} == {
        k: v for k, v in one.items() if k not in MEASURED
    }
    assert [c["partner"] for c in two["cost"]] == [c["partner"] for c in one["cost"]]
    assert all(p.read_bytes().startswith(PNG) for p in (tmp_path / "out" / "figures").iterdir())
