import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.birl import best_case_reward
from study.domains.decluttering import dishwasher_game
from study.humans import expected_reward_human, optimistic_human
from tests import naive
from tests.strategies import declutter_cases, games

BETAS = st.sampled_from([float("inf"), 0.5, 1.0, 5.0])


@given(declutter_cases(), BETAS, st.booleans(), st.sampled_from([optimistic_human, expected_reward_human]))
def test_policies_are_distributions_over_available_actions(case, beta, may_noop, make):
    game, config, *_ = case
    human = make(game, config.true_hypothesis, beta=beta, may_noop=may_noop)
    state = human.start_round(human.initial_state())
    for s in range(game.n_states):
        p = human.policy(state, s)
        assert p.sum() == pytest.approx(1.0)
        assert np.all(p >= 0)
        assert np.all(p[~game.available_human[s]] == 0)
        others = game.available_human[s].copy()
        others[game.human_noop] = False
        if not may_noop and others.any():
            assert p[game.human_noop] == 0


@given(declutter_cases())
def test_rational_optimistic_human_is_uniform_over_its_best_case_maxima(case):
    game, config, *_ = case
    theta = config.true_hypothesis
    human = optimistic_human(game, theta)
    r_bc = best_case_reward(game)[theta]
    state = human.initial_state()
    for s in range(game.n_states):
        p = human.policy(state, s)
        best = np.isclose(r_bc[s], r_bc[s].max(), rtol=0, atol=1e-9)
        assert np.allclose(p[best], 1 / best.sum())
        assert np.all(p[~best] == 0)


def test_boltzmann_human_follows_eq_3_and_approaches_the_rational_one():
    game = dishwasher_game()
    s = game.initial_state
    values = best_case_reward(game)[0, s]
    p = optimistic_human(game, 0, beta=1.0).policy(None, s)
    expected = np.exp(values - values.max())
    assert np.allclose(p, expected / expected.sum())
    sharp = optimistic_human(game, 0, beta=200.0).policy(None, s)
    assert np.allclose(sharp, optimistic_human(game, 0).policy(None, s))


def test_expected_reward_human_averages_over_robot_actions():
    game = dishwasher_game()
    # Human cup: the robot's cup takes it (8), its bowl leaves it (11 + 5), its wait leaves it (11).
    # Human bowl: 5 + 8, 5 + 5, 5. Human wait: 8, 5, 0. Means over the three robot actions:
    values = np.array([35.0, 28.0, 13.0]) / 3
    p = expected_reward_human(game, 0, beta=1.0).policy(None, game.initial_state)
    assert np.allclose(p, np.exp(values - values.max()) / np.exp(values - values.max()).sum())


@pytest.mark.parametrize("beta", [0.0, -2.0, float("nan")])
def test_human_beta_must_be_positive(beta):
    with pytest.raises(ValueError, match="beta must be positive"):
        optimistic_human(dishwasher_game(), 0, beta=beta)


def test_human_theta_must_be_a_hypothesis():
    with pytest.raises(ValueError, match="theta 5"):
        expected_reward_human(dishwasher_game(), 5)


@given(games(), BETAS, st.booleans(), st.sampled_from(["optimistic", "expected"]))
def test_myopic_humans_match_the_naive_definitions_of_section_9_3_1(case, beta, may_noop, kind):
    game, theta = case
    make, reference = {
        "optimistic": (optimistic_human, naive.optimistic_policy),
        "expected": (expected_reward_human, naive.expected_policy),
    }[kind]
    human = make(game, theta, beta=beta, may_noop=may_noop)
    state = human.start_round(human.initial_state())
    for s in range(game.n_states):
        expected = reference(game, theta, beta, may_noop, s)
        p = human.policy(state, s)
        for a_h in range(game.n_human_actions):
            assert p[a_h] == pytest.approx(expected.get(a_h, 0.0), abs=1e-12), (s, a_h)


def test_a_human_that_may_not_wait_waits_only_when_nothing_else_is_left():
    game = dishwasher_game()
    cup, bowl, wait = 0, 1, 2
    human = optimistic_human(game, 0, beta=1.0, may_noop=False)
    start = human.policy(None, game.initial_state)
    assert start[wait] == 0 and start[cup] > 0 and start[bowl] > 0
    end = int(np.flatnonzero(game.terminal)[0])
    assert human.policy(None, end).tolist() == [0.0, 0.0, 1.0]


def test_the_factories_label_their_humans_and_check_the_hypothesis():
    game = dishwasher_game()
    assert (
        optimistic_human(game, 0).name == "optimistic" and expected_reward_human(game, 1).name == "expected"
    )
    for make in (optimistic_human, expected_reward_human):
        human = make(game, 1)
        assert (human.theta, human.beta, human.may_noop) == (1, float("inf"), True)
        for theta in (-1, game.n_hypotheses):
            with pytest.raises(ValueError, match=f"theta {theta} is not a hypothesis index in \\[0, 2\\)"):
                make(game, theta)
