"""Rounds of play and the metrics: the accounting against the naive composite reward, by hand."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.domains.decluttering import dishwasher_game
from study.domains.space_fortress import figure_11_game
from study.humans import expected_reward_human, optimistic_human, pedagogic_human
from study.interaction import fraction_of_baseline_gap, fraction_of_optimal, interact
from study.robots.base import Step
from study.robots.bayesian import baisl, bal
from study.robots.pragped import pragped
from study.robots.wait import always_wait
from tests import naive
from tests.strategies import games


@pytest.mark.parametrize(
    ("team_return", "optimum", "offset", "expected"),
    [(8.0, 10.0, 0.0, 0.8), (-3.0, 10.0, 0.0, 0.0), (-10.0, 10.0, 100.0, 90 / 110), (10.0, 10.0, 0.0, 1.0)],
)
def test_fraction_of_optimal_by_hand(team_return, optimum, offset, expected):
    value = fraction_of_optimal(team_return, optimum, offset=offset)
    assert value == pytest.approx(expected, abs=1e-15)
    assert value == pytest.approx(naive.fraction_of_optimal(team_return, optimum, offset), abs=1e-15)


@pytest.mark.parametrize(("optimum", "offset"), [(0.0, 0.0), (-5.0, 0.0), (-100.0, 100.0), (-101.0, 100.0)])
def test_a_fraction_of_a_non_positive_optimum_is_refused(optimum, offset):
    with pytest.raises(ValueError, match="must be positive"):
        fraction_of_optimal(1.0, optimum, offset=offset)


@pytest.mark.parametrize(
    ("team_return", "optimum", "baseline", "expected"),
    [
        (18.0, 18.0, -24.0, 1.0),
        (-24.0, 18.0, -24.0, 0.0),
        (-3.0, 18.0, -24.0, 0.5),
        (-30.0, 18.0, -24.0, -1 / 7),
    ],
)
def test_fraction_of_the_baseline_gap_by_hand(team_return, optimum, baseline, expected):
    assert fraction_of_baseline_gap(team_return, optimum, baseline) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("baseline", [18.0, 20.0])
def test_a_baseline_that_reaches_the_optimum_is_refused(baseline):
    with pytest.raises(ValueError, match="must exceed the baseline"):
        fraction_of_baseline_gap(18.0, 18.0, baseline)


@given(
    games(horizon=5),
    st.integers(0, 2**31 - 1),
    st.sampled_from(["bal", "baisl", "wait"]),
    st.sampled_from([float("inf"), 1.0]),
)
def test_a_rounds_return_is_the_sum_of_the_naive_composite_rewards_of_its_steps(case, seed, robot_name, beta):
    game, theta = case
    robot = {"bal": bal, "baisl": baisl, "wait": always_wait}[robot_name](game, seed=seed)
    human = expected_reward_human(game, theta, beta=beta)
    result = interact(game, theta, robot, human, rounds=3, rng=np.random.default_rng(seed))
    assert result.optimum == pytest.approx(naive.optimum(game, theta), abs=1e-9)
    for played in result.rounds:
        s = game.initial_state
        total = 0.0
        for record in played.steps:
            step = record.step
            assert step.state == s and step.robot_action == record.decision.action
            assert game.T[s, step.robot_action, step.human_action, step.next_state] > 0
            reward = naive.composite(game, theta, s, step.robot_action, step.human_action, step.next_state)
            assert record.reward == pytest.approx(reward, abs=1e-12)
            total += reward
            s = step.next_state
        assert played.team_return == pytest.approx(total, abs=1e-9)
        # A round ends at a terminal state or after `horizon` steps, and says which.
        assert played.ended == bool(game.terminal[s])
        assert played.ended or len(played.steps) == game.horizon
        assert all(not game.terminal[r.step.state] for r in played.steps)
    if result.optimum > 0:
        expected = [naive.fraction_of_optimal(r.team_return, result.optimum) for r in result.rounds]
        assert np.allclose(result.fractions, expected, atol=1e-12)


def test_the_robot_that_always_waits_waits_and_stalls_team_space_fortress():
    game = figure_11_game()
    robot = always_wait(game)
    result = interact(game, 0, robot, optimistic_human(game, 0), rounds=2, rng=np.random.default_rng(0))
    for played in result.rounds:
        assert all(r.step.robot_action == game.robot_noop for r in played.steps)
        # The human cannot complete all four task actions alone (three at most), so it never shoots.
        assert not played.ended and len(played.steps) == game.horizon
    # Every step costs 2 and the human earns its values (bait 9 + 9, and -3 if it also positions to
    # shoot, a tie of best-case rewards for the rational human): 18 - 42 = -24 or -27, which the +100
    # offset turns into 76 or 73 of 118, about 64 % of optimal for doing nothing.
    values = dict(zip((0, 1, 3, 4), (9.0, 9.0, -3.0, -3.0), strict=True))
    for played, fraction in zip(result.rounds, result.fractions, strict=True):
        done = {r.step.human_action for r in played.steps if r.step.next_state != r.step.state}
        assert played.team_return == -2.0 * game.horizon + sum(values[a] for a in done)
        assert played.team_return in (-24.0, -27.0)
        assert fraction == pytest.approx((100 + played.team_return) / 118)


def test_the_robot_that_always_waits_needs_a_no_op_everywhere():
    game = dishwasher_game()
    with pytest.raises(ValueError, match="no always-available robot No-Op"):
        always_wait(dataclasses.replace(game, robot_noop=None))
    with pytest.raises(ValueError, match="start_round"):
        always_wait(game).decide(always_wait(game).initial_state(), game.initial_state)


def test_the_paper_metric_has_no_offset_unless_given_and_takes_any_positive_optimum():
    assert fraction_of_optimal(0.25, 0.5) == 0.5
    assert fraction_of_optimal(-0.1, 0.5) == 0.0


def test_the_robot_that_always_waits_by_its_defaults():
    game = figure_11_game()
    robot = always_wait(game)
    assert (robot.name, robot.seed) == ("Always wait", 0)
    decision = robot.decide(robot.start_round(robot.initial_state()), game.initial_state)
    expected = np.full(game.n_robot_actions, -np.inf)
    expected[game.robot_noop] = 0.0
    assert np.array_equal(decision.scores, expected) and decision.action == game.robot_noop
    assert decision.belief is None and decision.departs is None
    with pytest.raises(ValueError, match="seed must be non-negative, got -2"):
        always_wait(game, seed=-2)
    # No-Op available in some states only: refused.
    available = game.available_robot.copy()
    available[game.initial_state, game.robot_noop] = False
    available[game.initial_state, 1] = True
    with pytest.raises(ValueError, match="no always-available robot No-Op"):
        always_wait(dataclasses.replace(game, available_robot=available))


def test_a_round_with_the_pedagogic_human_keeps_its_model_of_the_robots_belief_in_step():
    game = dishwasher_game()
    robot = pragped(game)
    human = pedagogic_human(game, 0, solution=robot.solution)
    result = interact(game, 0, robot, human, rounds=2, rng=np.random.default_rng(1))
    # The human models the Prag-Ped robot's belief: replaying the steps through the human gives,
    # before every step, the belief the robot decided with.
    state = human.initial_state()
    for played in result.rounds:
        state = human.start_round(state)
        for record in played.steps:
            assert np.allclose(state.belief, record.decision.belief)
            state = human.observe(state, record.step)


def test_interact_needs_a_round():
    game = dishwasher_game()
    with pytest.raises(ValueError, match="rounds must be at least 1, got 0"):
        interact(game, 0, bal(game), optimistic_human(game, 0), rounds=0, rng=np.random.default_rng(0))


def test_the_robot_that_always_waits_refuses_a_decision_outside_a_round():
    game = figure_11_game()
    robot = always_wait(game)
    with pytest.raises(ValueError, match="start_round must be called before decide"):
        robot.decide(robot.initial_state(), game.initial_state)
    clock = robot.start_round(robot.initial_state())
    with pytest.raises(ValueError, match="state"):
        robot.decide(clock, game.n_states)
    wait = Step(game.initial_state, game.robot_noop, game.human_noop, game.initial_state)
    for _ in range(game.horizon):
        clock = robot.observe(clock, wait)
    with pytest.raises(ValueError, match="past the round's horizon"):
        robot.decide(clock, game.initial_state)
