"""``icpl simulate`` end to end: outputs, determinism across workers, and bad options."""

import csv
import io
import json
import shlex

import pytest

from server.cli import build_parser, main
from server.commands.simulate import plan
from server.simulation.outputs import GAME_COLUMNS
from server.simulation.progress import ProgressBar, format_duration
from study.experiments import EXPERIMENTS
from study.robots.registry import HUMANS, ROBOTS

SUMMARY_HEADER = [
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
]


def registered(names):
    return ",".join(n for n in names if n in ROBOTS or n in HUMANS)


def simulate(out, *options):
    return main(["simulate", "--quiet", "--out", str(out), *options])


def tiny(name, rounds=1):
    """The experiment with its registered robots and humans, two configurations and ``rounds`` rounds."""
    experiment = EXPERIMENTS[name]
    options = [
        "--experiment",
        name,
        "--robots",
        registered(experiment.robots),
        "--humans",
        registered(experiment.humans),
    ]
    if experiment.domain in ("dishwasher", "space-fortress-figure-11"):
        options += [] if experiment.domain == "dishwasher" else ["--rounds", str(rounds)]
    else:
        options += ["--configs", "2", "--rounds", str(rounds)]
    return options


def read_csv(path):
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


PAPER_EXPERIMENTS = sorted(set(EXPERIMENTS) - {"figures2-3"})
"""Every experiment but the union of Figures 2 and 3 (whose definition ``test_experiments`` checks)."""


@pytest.mark.parametrize("name", PAPER_EXPERIMENTS)
def test_each_experiment_writes_its_outputs_and_is_the_same_on_one_or_two_workers(tmp_path, name, capsys):
    one, two = tmp_path / "one", tmp_path / "two"
    assert simulate(one, *tiny(name), "--workers", "1", "--seed", "7") == 0
    assert simulate(two, *tiny(name), "--workers", "2", "--seed", "7") == 0
    for table in ("results.csv", "games.csv", "paired.csv"):
        assert (one / table).read_bytes() == (two / table).read_bytes()

    record = json.loads((one / "results.json").read_text())
    settings = record["settings"]
    summary = read_csv(one / "results.csv")
    assert list(summary[0]) == SUMMARY_HEADER
    combos = (
        len(settings["robots"])
        * len(settings["humans"])
        * len(settings["betas"])
        * len(settings["robot_betas"])
        * len(settings["lambdas"])
    )
    assert len(summary) == combos * settings["rounds"]
    assert {int(r["round"]) for r in summary} == set(range(1, settings["rounds"] + 1))
    assert {r["beta"] for r in summary} == {str(b) if b == "inf" else f"{b:g}" for b in settings["betas"]}
    assert {r["robot_beta"] for r in summary} == {f"{b:g}" for b in settings["robot_betas"]}
    for row in summary:
        assert 0.0 <= float(row["mean"]) <= 1.0
        assert int(row["n"]) == settings["configs"]
    assert record["summary"][0].keys() == set(SUMMARY_HEADER)

    games = read_csv(one / "games.csv")
    assert len(games) == settings["configs"] * combos * settings["rounds"]
    values = [c for c in games[0] if c.startswith(("human_", "robot_")) and c not in GAME_COLUMNS]
    assert values and len(values) % 2 == 0
    assert {"config", "robot", "human", "beta", "round", "return", "optimum"} <= set(games[0])
    assert {int(g["config"]) for g in games} == set(range(settings["configs"]))

    pairs = read_csv(one / "paired.csv")
    n_robots = len(settings["robots"])
    # every round, and the whole game as round 0
    assert len(pairs) == n_robots * (n_robots - 1) // 2 * combos // n_robots * (settings["rounds"] + 1)
    figures = sorted(one.glob("*.png"))
    assert len(figures) >= len(settings["betas"]) * len(settings["robot_betas"]) * len(settings["lambdas"])
    assert all(f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in figures)
    assert "fully resolved" in (one / "command.txt").read_text()
    assert "round" in capsys.readouterr().out


def test_the_resolved_command_reproduces_the_run(tmp_path):
    first = tmp_path / "first"
    options = ["--experiment", "figure3", "--robots", "bal,baisl", "--humans", "optimistic", "--configs", "3"]
    assert simulate(first, *options, "--rounds", "3", "--preset", "authors-code", "--seed", "3") == 0
    resolved = (first / "command.txt").read_text().split("# fully resolved\n")[1].strip()
    words = shlex.split(resolved)[1:]
    again = tmp_path / "again"
    words = [w if not w.startswith("--out=") else f"--out={again}" for w in words]
    assert main([*words, "--quiet"]) == 0
    assert (first / "games.csv").read_bytes() == (again / "games.csv").read_bytes()
    assert plan(build_parser().parse_args(words)).settings.preset == "authors-code"


def test_rounds_are_numbered_from_one_in_every_table(tmp_path):
    options = [
        "--robots",
        "bal,baisl",
        "--humans",
        "optimistic,expected",
        "--betas",
        "inf,2.5",
        "--configs",
        "3",
    ]
    assert simulate(tmp_path, *options, "--rounds", "4", "--workers", "2") == 0
    summary = read_csv(tmp_path / "results.csv")
    assert len(summary) == 2 * 2 * 2 * 4
    assert [r["round"] for r in summary[:4]] == ["1", "2", "3", "4"]
    assert {r["beta"] for r in summary} == {"inf", "2.5"}
    games = read_csv(tmp_path / "games.csv")
    assert len(games) == 3 * len(summary)
    assert {g["round"] for g in games} == {"1", "2", "3", "4"}
    assert {p.name for p in tmp_path.glob("*.png")} == {
        "rounds_beta-inf_robot-beta-1_lambda-0.9.png",
        "rounds_beta-2.5_robot-beta-1_lambda-0.9.png",
        "final_by_beta_lambda-0.9_robot-beta-1.png",
    }


def test_figure6_writes_each_robots_raw_return(tmp_path):
    assert simulate(tmp_path, "--experiment", "figure6") == 0
    games = {g["robot"]: float(g["return"]) for g in read_csv(tmp_path / "games.csv")}
    assert games["baisl"] - games["bal"] == pytest.approx(3.0)


def test_a_config_file_runs_the_given_configurations(tmp_path):
    case = [
        {"human_values": [2, 3, 9], "robot_values": [3, 2, 6], "counts": [1, 1, 2]},
        {
            "human_values": [5, 1, 8],
            "robot_values": [1, 5, 7],
            "counts": [1, 1, 1],
            "hypotheses": [[5, 1, 8], [8, 1, 5]],
        },
    ]
    path = tmp_path / "case.json"
    path.write_text(json.dumps(case))
    out = tmp_path / "out"
    assert (
        simulate(
            out,
            "--config-file",
            str(path),
            "--robots",
            "bal,baisl",
            "--humans",
            "optimistic",
            "--rounds",
            "2",
        )
        == 0
    )
    games = read_csv(out / "games.csv")
    first = next(g for g in games if g["config"] == "0")
    assert [float(first[f"human_{t}"]) for t in ("heavy_fragile", "heavy_non_fragile", "light_fragile")] == [
        2,
        3,
        9,
    ]
    assert json.loads((out / "results.json").read_text())["settings"]["configs"] == 2


def test_list_experiments_names_every_experiment(capsys):
    assert main(["simulate", "--list-experiments"]) == 0
    out = capsys.readouterr().out
    for name in EXPERIMENTS:
        assert name in out


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--robots", "bal,robocop"], "unknown robot 'robocop'"),
        (["--robots", "bal", "--configs", "0"], "configurations must be at least 1"),
        (["--robots", "bal", "--configs", "many"], "--configs must be a whole number"),
        (["--robots", "bal", "--betas", "0"], "beta must be positive"),
        (["--robots", "bal", "--betas", "inf,-2"], "beta must be positive"),
        (["--robots", "bal", "--lambdas", "0.3"], "lambda must lie in"),
        (["--robots", "bal", "--workers", "0"], "--workers must be at least 1"),
        (["--robots", "bal", "--preset", "fancy"], "no preset 'fancy'"),
        (["--experiment", "figure42"], "unknown experiment"),
        (["--robots", "bal", "--domain", "kitchen"], "unknown domain"),
        (["--robots", "bal", "--config-file", "/nonexistent/case.json"], "cannot read the config file"),
        (["--robots", "bal", "--domain", "space-fortress", "--counts", "1,1,1"], "no object counts"),
    ],
)
def test_invalid_options_exit_non_zero_with_one_line_before_any_work(tmp_path, capsys, options, message):
    out = tmp_path / "never"
    assert simulate(out, *options) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("icpl simulate: error:")
    assert not out.exists()


def test_a_non_writable_output_folder_is_refused(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert simulate(blocker / "out", "--robots", "bal") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write to the output folder" in err


def test_a_bad_config_file_is_refused_with_its_place(tmp_path, capsys):
    path = tmp_path / "case.json"
    path.write_text(json.dumps([{"human_values": [1, 2], "robot_values": [1, 2, 3], "counts": [1, 1, 1]}]))
    assert simulate(tmp_path / "out", "--robots", "bal", "--config-file", str(path)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "configuration 1" in err and "human_values" in err


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_shows_done_elapsed_and_remaining():
    clock, stream = Clock(), io.StringIO()
    bar = ProgressBar(10, stream, label="figure2", width=10, clock=clock)
    for done in range(1, 11):
        clock.now = 3.0 * done
        bar.update(done)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10
    assert lines[2] == "figure2 ━━━         3/10 configurations  elapsed 0:00:09 remaining 0:00:21"
    assert lines[-1].endswith("10/10 configurations  elapsed 0:00:30 remaining 0:00:00")


def test_progress_bar_redraws_in_place_on_a_terminal_and_logs_tenths_elsewhere(monkeypatch):
    for variable in ("TTY_COMPATIBLE", "FORCE_COLOR", "NO_COLOR", "TERM"):
        monkeypatch.delenv(variable, raising=False)
    clock, terminal = Clock(), Terminal()
    bar = ProgressBar(200, terminal, label="x", clock=clock)
    for done in range(1, 201):
        clock.now = done
        bar.update(done)
    drawn = terminal.getvalue()
    assert 200 <= drawn.count("\r") <= 201 and drawn.endswith("\n\x1b[?25h") and "200/200" in drawn
    log = io.StringIO()
    bar = ProgressBar(200, log, label="x", clock=Clock())
    for done in range(1, 201):
        bar.update(done)
    assert len(log.getvalue().splitlines()) == 11
    assert "\x1b" not in log.getvalue()


def test_a_terminal_bar_is_redrawn_at_most_ten_times_a_second_and_closed_by_its_block():
    clock, terminal = Clock(), Terminal()
    with ProgressBar(1000, terminal, label="x", clock=clock) as bar:
        for done in range(1, 500):
            clock.now = done / 100
            bar.update(done)
    drawn = terminal.getvalue()
    assert 40 <= drawn.count("\r") <= 52 and "499/1000" in drawn
    assert drawn.endswith("\x1b[?25h")


def test_format_duration():
    assert [format_duration(s) for s in (0, 59.4, 61, 3725)] == ["0:00", "0:59", "1:01", "1:02:05"]


def test_a_config_file_that_cannot_be_scored_is_refused_before_any_game(tmp_path, capsys):
    # Values of 0, no reward per object and a step cost (authors-code): the optimum is negative.
    path = tmp_path / "case.json"
    path.write_text(json.dumps([{"human_values": [0, 0, 0], "robot_values": [0, 0, 0], "counts": [0, 0, 1]}]))
    out = tmp_path / "never"
    assert simulate(out, "--robots", "bal", "--config-file", str(path), "--preset", "authors-code") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "configuration 1 cannot be scored: its optimum -2" in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--metric", "median"], "unknown metric 'median'"),
        (["--pedagogic-model", "psychic"], "pedagogic_model must be one of"),
        (["--robot-betas", "1,inf"], "finite"),
        (["--study", "/nonexistent/study.toml"], "cannot be read"),
        (
            ["--study", "server/studies/pilot.toml", "--counts", "1,1,1"],
            "--study sets the decluttering layout",
        ),
    ],
)
def test_new_options_are_checked_before_any_work(tmp_path, capsys, options, message):
    out = tmp_path / "never"
    assert simulate(out, "--robots", "bal", *options) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not out.exists()


def test_a_study_file_gives_the_layout_rounds_and_participants_rewards(tmp_path):
    out = tmp_path / "pilot"
    options = ["--study", "server/studies/pilot.toml", "--robots", "bal,baisl", "--humans", "optimistic"]
    assert simulate(out, *options, "--configs", "3", "--robot-betas", "1,5", "--seed", "4") == 0
    record = json.loads((out / "results.json").read_text())
    settings = record["settings"]
    assert settings["rounds"] == 3 and settings["configs"] == 3 and settings["preset"] == "paper"
    assert {tuple(c["counts"]) for c in settings["given"]} == {(1, 2, 2)}
    for given in settings["given"]:
        values = given["human_values"]
        assert len(set(values)) == 3 and all(v == int(v) and 1 <= v <= 9 for v in values)
        assert sorted(given["robot_values"]) == sorted(values)
    assert {r["robot_beta"] for r in read_csv(out / "results.csv")} == {"1", "5"}
    departed = [r for r in read_csv(out / "results.csv") if r["robot"] == "baisl"]
    assert all(0 <= float(r["departures"]) <= float(r["departed"]) <= 1 for r in departed)
    pairs = read_csv(out / "paired.csv")
    assert {(p["robot"], p["versus"]) for p in pairs} == {("bal", "baisl")}
    assert "--study=server/studies/pilot.toml" in (out / "command.txt").read_text()


def test_the_baseline_metric_writes_the_baseline_return_of_every_round(tmp_path):
    out = tmp_path / "tsf"
    options = ["--experiment", "figure9", "--robots", "bal,wait", "--humans", "optimistic", "--configs", "2"]
    assert simulate(out, *options, "--rounds", "2", "--metric", "baseline", "--robot-betas", "1") == 0
    games = read_csv(out / "games.csv")
    for game in games:
        assert game["baseline"] != ""
        if game["robot"] == "wait":
            assert float(game["fraction"]) == 0.0 and game["stalled"] == "1" and game["steps"] == "21"
    assert "(R - B) / (R* - B)" in json.loads((out / "results.json").read_text())["metric"]


@pytest.mark.parametrize("command", ["simulate", "serve", "bots"])
def test_every_commands_help_prints(command, capsys):
    """argparse formats help strings with %: a literal one must be written %%."""
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    assert "usage:" in capsys.readouterr().out
