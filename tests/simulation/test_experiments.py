"""The pure core of the experiments: settings, configurations, games and their summary."""

import dataclasses
import math

import numpy as np
import pytest

from study.domains.decluttering import PRESETS, distinct_permutations
from study.experiments import (
    EXPERIMENTS,
    INF,
    WHOLE_GAME,
    ConfigurationResult,
    GameRow,
    check_settings,
    configuration_from_mapping,
    configurations,
    custom_experiment,
    format_beta,
    game_stream,
    get_domain,
    get_experiment,
    paired_summary,
    robot_parameters,
    robot_seed,
    run_configuration,
    settings_for,
    shared_parameters,
    summarize,
)
from study.humans import optimistic_human
from study.interaction import fraction_of_optimal, interact
from study.robots.bayesian import baisl, bal
from study.robots.maxent import MaxEntFitStore
from study.robots.registry import HUMANS, ROBOTS, make_robot


def small(name, **overrides):
    """An experiment's settings restricted to the registered robots and humans, two configurations."""
    experiment = get_experiment(name)
    fields = {
        "robots": tuple(r for r in experiment.robots if r in ROBOTS),
        "humans": tuple(h for h in experiment.humans if h in HUMANS),
        "configs": min(experiment.configs, 2),
        "rounds": min(experiment.rounds, 2),
    }
    return settings_for(experiment, **{**fields, **overrides})


def test_every_experiment_resolves_and_validates():
    for name in EXPERIMENTS:
        settings = small(name)
        labels = check_settings(settings)
        assert set(labels) == set(settings.robots)


def test_experiments_follow_the_paper():
    assert get_experiment("figure2").betas == (INF,)
    assert get_experiment("figure3").betas == (1.0,)
    assert get_experiment("figure7").lambdas == (0.6, 0.7, 0.8, 0.9, 1.0)
    assert get_experiment("figure8").betas == (1.0, 2.5, 5.0, 15.0)
    # Every figure runs the robots at the paper's β = 1 and at the authors' code's β = 5; the
    # experiments beyond the paper (BaPL) take the preset's.
    figures = {e.robot_betas for e in EXPERIMENTS.values() if e.name.startswith("figure")}
    assert figures == {(1.0, 5.0)}
    assert {e.robot_betas for e in EXPERIMENTS.values() if e.name.startswith("bapl")} == {None}
    for name in ("figure9", "figure10"):
        assert "wait" in get_experiment(name).robots
    for name in ("figure9", "figure10"):
        assert (get_experiment(name).configs, get_experiment(name).rounds) == (20, 3)
    assert (get_experiment("figure2").configs, get_experiment("figure2").rounds) == (100, 6)


def test_the_full_grid_is_figures_2_and_3_together():
    grid, two, three = (get_experiment(n) for n in ("figures2-3", "figure2", "figure3"))
    assert grid.betas == two.betas + three.betas
    assert (
        dataclasses.replace(grid, name="figure2", figure=two.figure, claim=two.claim, betas=two.betas) == two
    )


def test_robot_settings_come_from_the_preset_unless_fixed():
    for preset in PRESETS.values():
        settings = settings_for(get_experiment("figure2"), preset=preset.name)
        assert settings.robot_betas == (1.0, 5.0)
        assert settings.learning_starts_round == preset.learning_starts_round
        assert settings.humans_may_noop == preset.humans_may_noop
        assert settings.info_gain_weight == preset.info_gain_weight
        assert settings_for(custom_experiment(), preset=preset.name).robot_betas == (preset.robot_beta,)
    overridden = settings_for(get_experiment("figure2"), preset="authors-code", robot_betas=(2.0,))
    assert overridden.robot_betas == (2.0,)
    assert (overridden.metric, overridden.pedagogic_model) == ("optimum", "conditioned")


def test_unknown_names_are_rejected():
    with pytest.raises(ValueError, match="unknown experiment"):
        get_experiment("figure99")
    with pytest.raises(ValueError, match="no preset"):
        settings_for(get_experiment("figure2"), preset="nope")
    with pytest.raises(ValueError, match="unknown domain"):
        get_domain("kitchen")
    with pytest.raises(ValueError, match="unknown setting"):
        settings_for(get_experiment("figure2"), colour="red")


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"robots": ("bal", "robocop")}, "unknown robot 'robocop'"),
        ({"robots": ("bal", "bal")}, "listed twice"),
        ({"robots": ()}, "at least one robot"),
        ({"humans": ("stubborn",)}, "unknown human model"),
        ({"configs": 0}, "configurations must be at least 1"),
        ({"rounds": 0}, "rounds must be at least 1"),
        ({"betas": (0.0,)}, "beta must be positive"),
        ({"betas": (-1.0,)}, "beta must be positive"),
        ({"betas": (math.nan,)}, "beta must be positive"),
        ({"lambdas": (0.5,)}, "lambda"),
        ({"robot_betas": (INF,)}, "finite"),
        ({"robot_betas": (1.0, 1.0)}, "listed twice"),
        ({"robot_betas": ()}, "at least one robot beta"),
        ({"metric": "median"}, "unknown metric 'median'"),
        ({"pedagogic_model": "telepathic"}, "pedagogic_model must be one of"),
        ({"pragped_lookahead": -1}, "lookahead must be 'exact' or >= 0"),
        ({"info_gain_weight": -1.0}, "information-gain weight"),
        ({"counts": (1, 1)}, "counts must give 3"),
        ({"counts": (0, 0, 0)}, "at least one object"),
        ({"seed": -1}, "seed"),
    ],
)
def test_check_settings_rejects_bad_values(overrides, message):
    settings = settings_for(get_experiment("figure2"), robots=("bal", "baisl"), humans=("optimistic",))
    with pytest.raises(ValueError, match=message):
        check_settings(dataclasses.replace(settings, **overrides))


def test_check_settings_reports_parameters_a_robot_refuses():
    settings = settings_for(get_experiment("figure2"), robots=("baisl",), humans=("optimistic",))
    with pytest.raises(ValueError, match="info_gain_weight"):
        check_settings(dataclasses.replace(settings, info_gain_weight=0.0))
    assert check_settings(dataclasses.replace(settings, robots=("bal",), info_gain_weight=0.0)) == {
        "bal": "BaL"
    }


def test_the_dishwasher_is_a_single_configuration():
    settings = settings_for(get_experiment("figure6"))
    assert settings.preset == "figure6"
    with pytest.raises(ValueError, match="single configuration"):
        check_settings(dataclasses.replace(settings, configs=2))


def test_a_robot_gets_only_the_settings_it_takes():
    settings = settings_for(get_experiment("figure2"), info_gain_weight=7.0, pedagogic_model="marginal")
    assert robot_parameters("bal", settings, 0.8, 3.0) == {
        "lam": 0.8,
        "beta": 3.0,
        "learning_starts_round": 0,
    }
    assert robot_parameters("baisl", settings, 0.8, 3.0)["info_gain_weight"] == 7.0
    assert robot_parameters("pragped", settings, 0.8, 3.0) == {
        "beta": 3.0,
        "pedagogic_model": "marginal",
        "lookahead": 1,
    }
    assert robot_parameters("wait", settings, 0.8, 3.0) == {}
    # --pragped-lookahead is Prag-Ped's: BaPL, whose lookahead is another search's, keeps its own.
    deeper = dataclasses.replace(settings, pragped_lookahead=2)
    assert robot_parameters("pragped", deeper, 0.8, 3.0)["lookahead"] == 2
    assert "lookahead" not in robot_parameters("bapl", deeper, 0.8, 3.0)


def test_a_configuration_does_not_depend_on_how_many_are_drawn():
    settings = small("figure2")
    five = configurations(dataclasses.replace(settings, configs=5))
    two = configurations(dataclasses.replace(settings, configs=2))
    assert five[:2] == two
    assert len(set(five)) == 5
    other = configurations(dataclasses.replace(settings, configs=2, seed=1))
    assert other != two


def test_run_configuration_plays_every_game_and_round():
    settings = small(
        "figure2", betas=(INF, 1.0), rounds=3, robots=("bal", "baisl"), humans=("optimistic", "expected")
    )
    config = configurations(settings)[0]
    result = run_configuration(settings, 0, config)
    assert result.human_values == config.human_values and result.robot_values == config.robot_values
    games = len(settings.robots) * len(settings.humans) * len(settings.betas) * len(settings.robot_betas)
    assert len(result.rows) == games * settings.rounds
    keys = {(r.robot, r.human, r.beta, r.robot_beta, r.lam) for r in result.rows}
    assert len(keys) == games
    for row in result.rows:
        assert 1 <= row.round <= settings.rounds
        assert row.fraction == fraction_of_optimal(row.team_return, row.optimum)
        assert row.team_return <= row.optimum + 1e-9
        assert row.baseline is None
        assert (row.departures is None) == (row.robot == "bal")
    again = run_configuration(settings, 0, config)
    assert again == result


def test_a_game_does_not_depend_on_the_other_games_of_its_configuration():
    settings = small("figure3", rounds=3, robots=("baisl", "bal"), humans=("optimistic",))
    config = configurations(settings)[0]
    both = run_configuration(settings, 0, config)
    alone = run_configuration(dataclasses.replace(settings, robots=("bal",)), 0, config)
    assert alone.rows == tuple(r for r in both.rows if r.robot == "bal")


def test_a_game_does_not_depend_on_the_games_of_other_humans_that_share_its_solution():
    """Prag-Ped's solution is shared by every human and ``β`` of a configuration: a cache, no more."""
    settings = small("figures2-3", rounds=3, robots=("pragped",), humans=("optimistic", "pedagogic"))
    config = configurations(settings)[1]
    both = run_configuration(settings, 1, config)
    for human in settings.humans:
        for beta in settings.betas:
            alone = run_configuration(
                dataclasses.replace(settings, humans=(human,), betas=(beta,)), 1, config
            )
            assert alone.rows == tuple(r for r in both.rows if (r.human, r.beta) == (human, beta))


def test_a_fit_store_kept_across_configurations_changes_no_result():
    """One store serves every configuration of a layout (MaxEnt never reads rewards): it only saves time."""
    settings = small("figures2-3", rounds=3, robots=("maxent",), configs=4)
    store = MaxEntFitStore()
    kept = [run_configuration(settings, i, c, store) for i, c in enumerate(configurations(settings))]
    fresh = [run_configuration(settings, i, c) for i, c in enumerate(configurations(settings))]
    assert kept == fresh
    (fits,) = store._fits.values()
    observed = {row.config for result in kept for row in result.rows}
    assert observed == {0, 1, 2, 3} and len(fits._weights) > 0


def test_summarize_gives_mean_and_standard_error_per_round():
    settings = settings_for(
        get_experiment("figure2"), robots=("bal",), humans=("optimistic",), configs=3, rounds=2
    )

    settings = dataclasses.replace(settings, robot_betas=(1.0,))

    def row(config, r, fraction):
        return GameRow(
            config, "bal", "optimistic", INF, 1.0, 0.9, r, fraction * 10, 10.0, fraction, 3, r == 1, None
        )

    results = [
        ConfigurationResult(0, (), (), (row(0, 1, 0.5), row(0, 2, 1.0))),
        ConfigurationResult(1, (), (), (row(1, 1, 0.7), row(1, 2, 1.0))),
        ConfigurationResult(2, (), (), (row(2, 1, 0.9), row(2, 2, 1.0))),
    ]
    first, second = summarize(settings, results)
    assert (first.round, first.n) == (1, 3)
    assert first.mean == pytest.approx(0.7)
    assert first.sem == pytest.approx(0.2 / math.sqrt(3))
    assert (second.mean, second.sem) == (1.0, 0.0)
    assert (first.stalled, second.stalled) == (1.0, 0.0)
    assert first.departed is None and first.departures is None
    (single,) = summarize(dataclasses.replace(settings, rounds=1), results[:1])
    assert single.sem is None and single.n == 1


def test_paired_summary_takes_differences_configuration_by_configuration():
    settings = settings_for(
        get_experiment("figure2"),
        robots=("bapl", "bal"),
        humans=("optimistic",),
        betas=(INF,),
        configs=3,
        rounds=2,
        robot_betas=(1.0,),
    )
    fractions = {"bapl": [(0.5, 1.0), (0.9, 0.8), (0.6, 1.0)], "bal": [(0.7, 1.0), (0.6, 0.8), (0.6, 0.9)]}

    def rows(config):
        return tuple(
            GameRow(config, robot, "optimistic", INF, 1.0, 0.9, r + 1, f * 10, 10.0, f, 5, False, None)
            for robot, per_config in fractions.items()
            for r, f in enumerate(per_config[config])
        )

    results = [ConfigurationResult(c, (), (), rows(c)) for c in range(3)]
    paired = {p.round: p for p in paired_summary(settings, results)}
    assert set(paired) == {0, 1, 2}
    assert all((p.robot, p.versus, p.n) == ("bapl", "bal", 3) for p in paired.values())
    first = [-0.2, 0.3, 0.0]
    assert paired[1].mean == pytest.approx(np.mean(first))
    assert paired[1].sem == pytest.approx(np.std(first, ddof=1) / math.sqrt(3))
    assert (paired[1].differ, paired[2].differ, paired[0].differ) == (2, 1, 3)
    whole = [np.mean([-0.2, 0.0]), np.mean([0.3, 0.0]), np.mean([0.0, 0.1])]
    assert paired[0].mean == pytest.approx(np.mean(whole))
    assert paired[0].sem == pytest.approx(np.std(whole, ddof=1) / math.sqrt(3))
    assert paired_summary(dataclasses.replace(settings, robots=("bal",)), results) == ()


def test_figure6_information_gain_gains_three_points():
    settings = settings_for(get_experiment("figure6"))
    check_settings(settings)
    result = run_configuration(settings, 0, configurations(settings)[0])
    returns = {row.robot: row.team_return for row in result.rows}
    assert returns["baisl"] - returns["bal"] == pytest.approx(3.0)


def test_format_beta():
    assert [format_beta(b) for b in (INF, 1.0, 2.5, 15.0)] == ["inf", "1", "2.5", "15"]


def test_configuration_from_mapping():
    domain = get_domain("declutter")
    config = configuration_from_mapping(
        {"human_values": [2, 4, 9], "robot_values": [3, 2, 7], "counts": [1, 1, 2]}, domain
    )
    assert config.human_values == (2.0, 4.0, 9.0) and config.counts == (1, 1, 2)
    assert config.hypotheses == distinct_permutations((2.0, 4.0, 9.0))
    given = configuration_from_mapping(
        {
            "human_values": [2, 4, 9],
            "robot_values": [3, 2, 7],
            "counts": [1, 1, 1],
            "hypotheses": [[9, 4, 2], [2, 4, 9]],
        },
        domain,
    )
    assert given.hypotheses == ((9.0, 4.0, 2.0), (2.0, 4.0, 9.0)) and given.true_hypothesis == 1


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ({"human_values": [1, 2, 3], "robot_values": [1, 2, 3]}, "missing"),
        (
            {"human_values": [1, 2], "robot_values": [1, 2, 3], "counts": [1, 1, 1]},
            "human_values must list 3",
        ),
        ({"human_values": [1, 2, "x"], "robot_values": [1, 2, 3], "counts": [1, 1, 1]}, "numbers"),
        ({"human_values": [1, 2, 3], "robot_values": [1, 2, 3], "counts": [1, 1.5, 1]}, "whole numbers"),
        ({"human_values": [1, 2, 3], "robot_values": [1, 2, 3], "counts": [0, 0, 0]}, "at least one object"),
        (
            {
                "human_values": [1, 2, 3],
                "robot_values": [1, 2, 3],
                "counts": [1, 1, 1],
                "hypotheses": [[3, 2, 1]],
            },
            "must include human_values",
        ),
        ({"human_values": [1, 2, 3], "robot_values": [1, 2, 3], "counts": [1, 1, 1], "extra": 1}, "unknown"),
        ([1, 2, 3], "JSON object"),
    ],
)
def test_configuration_from_mapping_rejects(entry, message):
    with pytest.raises(ValueError, match=message):
        configuration_from_mapping(entry, get_domain("declutter"))


def test_space_fortress_configurations_report_values_per_task_action():
    settings = small("figure9", robots=("bal",), humans=("optimistic",))
    result = run_configuration(settings, 0, configurations(settings)[0])
    assert len(result.human_values) == len(get_domain("space-fortress").type_names) == 4
    assert all(0 <= row.fraction <= 1 for row in result.rows)
    assert np.isfinite([row.optimum for row in result.rows]).all()


# -- robot β as a swept dimension, the metrics, stalls, departures and paired differences ----------


def test_each_robot_beta_plays_the_game_a_run_at_that_beta_alone_plays():
    settings = small(
        "figure3", rounds=2, robots=("bal", "baisl", "maxent"), humans=("optimistic", "pedagogic")
    )
    assert settings.robot_betas == (1.0, 5.0)
    config = configurations(settings)[0]
    both = run_configuration(settings, 0, config)
    for robot_beta in settings.robot_betas:
        alone = run_configuration(dataclasses.replace(settings, robot_betas=(robot_beta,)), 0, config)
        assert alone.rows == tuple(r for r in both.rows if r.robot_beta == robot_beta)
    by_beta = {
        b: [r.team_return for r in both.rows if r.robot == "maxent" and r.robot_beta == b] for b in (1, 5)
    }
    # MaxEnt has no β: with the same humans and stream it plays the same games at both robot β.
    optimistic = [r for r in both.rows if r.robot == "maxent" and r.human == "optimistic"]
    assert [r.team_return for r in optimistic if r.robot_beta == 1] == [
        r.team_return for r in optimistic if r.robot_beta == 5
    ]
    assert by_beta[1] and by_beta[5]


def test_a_robot_beta_reaches_the_robot():
    settings = small("figure3", rounds=2, robots=("bal",), humans=("optimistic",), robot_betas=(5.0,))
    config = configurations(settings)[0]
    rows = run_configuration(settings, 0, config).rows
    game = get_domain("declutter").build(config, PRESETS["paper"])
    theta = config.true_hypothesis
    robot = bal(game, beta=5.0, seed=robot_seed(0, 0, "bal"))
    human = optimistic_human(game, theta, beta=1.0)
    stream = np.random.default_rng(game_stream(0, 0, "optimistic", 1.0))
    result = interact(game, theta, robot, human, rounds=2, rng=stream)
    assert [r.team_return for r in rows] == list(result.returns)


def _scored_config_file(human, robot, counts):
    return configuration_from_mapping(
        {"human_values": human, "robot_values": robot, "counts": counts}, get_domain("declutter")
    )


def test_a_configuration_whose_optimum_is_not_positive_is_refused_before_any_game():
    # Values of 0 and an empty-handed step cost: every return is at most -1 (one step), so the
    # optimum is negative and "% of optimal" is undefined.
    bad = _scored_config_file([0, 0, 0], [0, 0, 0], [0, 0, 1])
    good = _scored_config_file([2, 4, 9], [4, 9, 2], [1, 1, 1])
    settings = settings_for(
        get_experiment("figure2"),
        robots=("bal",),
        humans=("optimistic",),
        given=(good, bad),
        preset="authors-code",
    )
    with pytest.raises(ValueError, match=r"configuration 2 cannot be scored: its optimum -2"):
        check_settings(settings)
    check_settings(dataclasses.replace(settings, given=(good,), configs=1))


def test_the_baseline_metric_scores_against_the_robot_that_always_waits_in_the_same_round():
    settings = small("figure9", rounds=3, robots=("bal", "wait"), humans=("optimistic",), metric="baseline")
    settings = dataclasses.replace(settings, betas=(1.0,), robot_betas=(1.0,))
    check_settings(settings)
    config = configurations(settings)[0]
    rows = run_configuration(settings, 0, config).rows
    wait = {r.round: r for r in rows if r.robot == "wait"}
    for row in rows:
        assert row.baseline == wait[row.round].team_return
        assert row.fraction == pytest.approx(
            (row.team_return - row.baseline) / (row.optimum - row.baseline), abs=1e-12
        )
    assert all(r.fraction == 0.0 for r in wait.values())
    # The human cannot finish Team Space Fortress alone (at most 3 of its 4 task actions each).
    assert all(r.stalled and r.steps == 21 for r in wait.values())


def test_the_baseline_metric_refuses_a_configuration_where_waiting_is_optimal():
    # One light object worth more to the human than to the robot: the human alone is optimal.
    alone = _scored_config_file([1, 1, 9], [1, 1, 1], [0, 0, 1])
    settings = settings_for(
        get_experiment("figure2"), robots=("bal",), humans=("optimistic",), given=(alone,), metric="baseline"
    )
    with pytest.raises(ValueError, match="a robot that always waits can reach the optimum"):
        check_settings(settings)


def test_departures_count_the_decisions_the_information_gain_changed():
    settings = small("figure2", rounds=2, robots=("baisl",), humans=("optimistic",), preset="authors-code")
    settings = dataclasses.replace(settings, robot_betas=(5.0,))
    config = configurations(settings)[0]
    rows = run_configuration(settings, 0, config).rows
    game = get_domain("declutter").build(config, PRESETS["authors-code"])
    theta = config.true_hypothesis
    robot = baisl(game, beta=5.0, learning_starts_round=1, seed=robot_seed(0, 0, "baisl"))
    human = optimistic_human(game, theta, may_noop=False)
    result = interact(
        game,
        theta,
        robot,
        human,
        rounds=2,
        rng=np.random.default_rng(game_stream(0, 0, "optimistic", INF)),
    )
    for row, played in zip(rows, result.rounds, strict=True):
        expected = 0
        for record in played.steps:
            d = record.decision
            eq4 = d.scores - settings.info_gain_weight * d.alpha * d.information_gain
            best = np.flatnonzero(eq4 >= eq4.max() - 1e-9)
            expected += d.action not in best
        assert row.departures == expected
    assert rows[0].departures > 0  # the first round does not learn: BaISL keeps seeking information


def test_paired_differences_are_taken_configuration_by_configuration():
    settings = small("figure2", rounds=2, robots=("bal", "baisl", "maxent"), humans=("optimistic",))
    settings = dataclasses.replace(settings, configs=3, robot_betas=(1.0,))
    results = [run_configuration(settings, i, c) for i, c in enumerate(configurations(settings))]
    rows = [row for row in paired_summary(settings, results) if row.round != WHOLE_GAME]
    assert {(r.robot, r.versus) for r in rows} == {("bal", "baisl"), ("bal", "maxent"), ("baisl", "maxent")}
    fraction = {(g.config, g.robot, g.round): g.fraction for res in results for g in res.rows}
    for row in rows:
        diffs = [fraction[(c, row.robot, row.round)] - fraction[(c, row.versus, row.round)] for c in range(3)]
        assert row.n == 3
        assert row.mean == pytest.approx(sum(diffs) / 3)
        assert row.sem == pytest.approx(np.std(diffs, ddof=1) / math.sqrt(3))


def test_the_prag_ped_solution_is_built_for_the_runs_reading_lookahead_and_robot_beta():
    settings = small("figure2", robots=("pragped",), humans=("pedagogic",), pedagogic_model="marginal")
    settings = dataclasses.replace(settings, pragped_lookahead=None)
    game = get_domain("declutter").build(configurations(settings)[0], PRESETS["paper"])
    (solution,) = shared_parameters(game, settings, 5.0).values()
    assert (solution.beta, solution.lookahead, solution.pedagogic_model) == (5.0, None, "marginal")
    robot = make_robot(
        "pragped", game, **robot_parameters("pragped", settings, 0.9, 5.0, {"solution": solution})
    )
    assert robot.solution is solution


def test_a_robot_without_a_beta_plays_once_for_every_robot_beta_though_its_fits_are_shared(monkeypatch):
    """MaxEnt's shared fits are a cache: they must not make its games differ between robot β values."""
    import study.experiments as experiments

    calls = []
    real = experiments.interact
    monkeypatch.setattr(experiments, "interact", lambda *a, **k: calls.append(1) or real(*a, **k))
    settings = settings_for(
        get_experiment("figure2"),
        robots=("maxent",),
        humans=("optimistic",),
        configs=1,
        robot_betas=(1.0, 5.0),
    )
    config = configurations(settings)[0]
    result = run_configuration(settings, 0, config)
    assert len(calls) == 1
    assert {row.robot_beta for row in result.rows} == {1.0, 5.0}
    assert "fits" in shared_parameters(get_domain("declutter").build(config, PRESETS["paper"]), settings, 1.0)
