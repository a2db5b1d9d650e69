import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.birl import best_case_reward, check_beta, entropy, potentials, predicted_policy, update_log_belief
from study.domains.decluttering import PRESETS, DeclutterConfig, ObjectType, declutter_game, dishwasher_game
from study.humans import optimistic_human
from study.interaction import interact
from study.robots.bayesian import baisl, bal
from tests import naive
from tests.strategies import declutter_cases, games, one_step_game


def test_best_case_reward_puts_the_robot_action_inside_t_and_r():
    game = dishwasher_game()
    r_bc = best_case_reward(game)
    s = game.initial_state
    cup, bowl, noop = 0, 1, 2
    # Under (cup 10, bowl 4): the human's cup with the robot's bowl is 11 + 5; the human's bowl with
    # the robot's cup is 5 + 8; waiting while the robot takes the cup is 8.
    assert r_bc[0, s].tolist() == [16.0, 13.0, 8.0]
    assert r_bc[1, s].tolist() == [10.0, 19.0, 8.0]
    assert potentials(game, 0.9)[:, s, cup].tolist() == [0.9, pytest.approx(0.1)]
    assert potentials(game, 0.9)[:, s, bowl].tolist() == [pytest.approx(0.1), 0.9]
    assert potentials(game, 0.9)[:, s, noop].tolist() == [pytest.approx(0.1), pytest.approx(0.1)]


@pytest.mark.parametrize("lam", [0.5, 0.4, 1.01, -1.0])
def test_lambda_outside_half_open_interval_is_rejected(lam):
    game = dishwasher_game()
    with pytest.raises(ValueError, match=r"lambda must lie in \(0.5, 1\]"):
        potentials(game, lam)
    with pytest.raises(ValueError, match="lambda"):
        bal(game, lam=lam)


@pytest.mark.parametrize("beta", [0.0, -1.0, float("inf"), float("nan")])
def test_robot_beta_must_be_positive_and_finite(beta):
    with pytest.raises(ValueError, match="beta must be positive and finite"):
        bal(dishwasher_game(), beta=beta)


def test_update_is_bayes_rule_with_the_thresholded_potential():
    log_b = np.log(np.array([0.2, 0.3, 0.5]))
    potential = np.array([0.9, 0.1, 0.9])
    posterior = np.exp(update_log_belief(log_b, potential, beta=2.0))
    expected = np.array([0.2, 0.3, 0.5]) * np.exp(2.0 * potential)
    assert np.allclose(posterior, expected / expected.sum())


@given(declutter_cases(), st.integers(0, 2**32 - 1), st.floats(0.1, 20.0))
def test_beliefs_stay_normalised_and_positive(case, seed, beta):
    game, *_ = case
    rng = np.random.default_rng(seed)
    potential = potentials(game, 0.9)
    log_b = np.full(game.n_hypotheses, -np.log(game.n_hypotheses))
    for _ in range(30):
        s = int(rng.integers(game.n_states))
        a_h = int(rng.choice(np.flatnonzero(game.available_human[s])))
        log_b = update_log_belief(log_b, potential[:, s, a_h], beta)
        assert np.all(np.isfinite(log_b))
        assert np.exp(log_b).sum() == pytest.approx(1.0)
    policy = predicted_policy(potential, game.available_human[None], beta)
    assert np.allclose(policy.sum(axis=-1), 1.0)
    assert np.all(policy[:, ~game.available_human] == 0.0)


@given(declutter_cases(max_count=2), st.integers(0, 2**32 - 1), st.sampled_from(["bal", "baisl"]))
def test_belief_mass_moves_onto_hypotheses_consistent_with_a_rational_optimistic_human(
    case, seed, robot_name
):
    game, config, _, preset = case
    theta = config.true_hypothesis
    make = bal if robot_name == "bal" else baisl
    robot = make(game, beta=preset.robot_beta)
    # The paper's optimistic human (No-Op allowed): every action it takes is a best action under θ^h.
    human = optimistic_human(game, theta)
    result = interact(game, theta, robot, human, rounds=3, rng=np.random.default_rng(seed))
    potential = robot.potential
    consistent = np.ones(game.n_hypotheses, dtype=bool)
    log_b = robot.initial_state().log_belief
    for round_result in result.rounds:
        for record in round_result.steps:
            step = record.step
            assert np.allclose(record.decision.belief, np.exp(log_b))
            # The true hypothesis rates every action of this human as a best action ...
            assert potential[theta, step.state, step.human_action] == robot.lam
            consistent &= potential[:, step.state, step.human_action] == robot.lam
            before = float(np.exp(log_b)[consistent].sum())
            log_b = update_log_belief(log_b, potential[:, step.state, step.human_action], robot.beta)
            # ... so every update moves mass onto the hypotheses consistent with all seen so far,
            # and the truth always holds the largest belief.
            assert np.exp(log_b)[consistent].sum() >= before - 1e-12
            assert np.exp(log_b)[theta] >= np.exp(log_b).max() - 1e-12
    assert consistent[theta]


def test_entropy_is_normalised_and_zero_for_a_single_hypothesis():
    assert entropy(np.log(np.full(6, 1 / 6))) == pytest.approx(1.0)
    assert entropy(np.array([0.0])) == 0.0
    assert entropy(np.log(np.array([1.0, 1e-300]))) == pytest.approx(0.0, abs=1e-12)


LAMBDAS = st.sampled_from([0.6, 0.9, 1.0])
BETAS = st.sampled_from([0.5, 1.0, 5.0])


@given(games(), LAMBDAS)
def test_best_case_reward_and_potentials_match_eq_2_and_line_3(case, lam):
    game, _ = case
    r_bc = best_case_reward(game)
    r = potentials(game, lam)
    for theta, s, a_h in itertools.product(
        range(game.n_hypotheses), range(game.n_states), range(game.n_human_actions)
    ):
        if not game.available_human[s, a_h]:
            assert r_bc[theta, s, a_h] == -np.inf
            continue
        assert r_bc[theta, s, a_h] == pytest.approx(naive.best_case(game, theta, s, a_h), abs=1e-12)
        assert r[theta, s, a_h] == pytest.approx(naive.potential(game, lam, theta, s, a_h), abs=1e-12)


@given(games(), LAMBDAS, BETAS, st.integers(0, 2**31 - 1))
def test_update_predicted_policy_and_entropy_match_algorithm_1(case, lam, beta, seed):
    game, _ = case
    rng = np.random.default_rng(seed)
    belief = list(rng.dirichlet(np.ones(game.n_hypotheses)))
    r = potentials(game, lam)
    s = int(rng.integers(game.n_states))
    for a_h in np.flatnonzero(game.available_human[s]):
        updated = np.exp(update_log_belief(np.log(belief), r[:, s, a_h], beta))
        assert np.allclose(updated, naive.observe(game, lam, beta, belief, s, a_h), atol=1e-12)
    per_hypothesis = predicted_policy(r[:, s, :], game.available_human[s], beta)
    for theta in range(game.n_hypotheses):
        expected = naive.predicted(game, lam, beta, theta, s)
        for a_h in range(game.n_human_actions):
            assert per_hypothesis[theta, a_h] == pytest.approx(expected.get(a_h, 0.0), abs=1e-12)
    mixture = np.array(belief) @ per_hypothesis
    for a_h, p in naive.mixture(game, lam, beta, belief, s).items():
        assert mixture[a_h] == pytest.approx(p, abs=1e-12)
    assert entropy(np.log(belief)) == pytest.approx(naive.entropy(belief), abs=1e-12)


@pytest.mark.parametrize(("gap", "tied"), [(0.0, True), (1e-10, True), (1e-6, False), (1.0, False)])
def test_actions_within_the_tie_tolerance_of_the_best_best_case_reward_are_both_best(gap, tied):
    # Appendix 9.2: "the human views no effective differences between the two strategies", so every
    # action attaining the best best-case reward gets λ, to a tolerance of 1e-9 (docs/science.md).
    light = ObjectType("light", heavy=False, fragile=False)
    values = (5.0, 5.0 - gap)
    config = DeclutterConfig(values, (1.0, 1.0), (1, 1), (values,))
    game = declutter_game(config, preset=PRESETS["paper"], types=(light, light))
    r = potentials(game, 0.9)[0, game.initial_state]
    assert r[0] == 0.9
    assert r[1] == (0.9 if tied else pytest.approx(0.1))
    assert r[2] == pytest.approx(0.1)


def test_entropy_of_beliefs_with_impossible_hypotheses_and_its_clipping():
    # A hypothesis with probability exactly 0 (log 0 = -inf) contributes nothing: 0 log 0 = 0.
    half = math.log(0.5)
    assert entropy(np.array([half, half, -np.inf])) == pytest.approx(math.log(2) / math.log(3), abs=1e-15)
    assert entropy(np.array([0.0, -np.inf])) == 0.0
    # Beliefs a hair off normalisation stay in [0, 1].
    assert entropy(np.array([1e-15, -50.0])) == 0.0
    assert entropy(np.log(np.array([0.5, 0.5])) - 1e-9) == 1.0
    # A batch of beliefs: one entropy per row.
    batch = np.array([[math.log(0.5), math.log(0.5)], [0.0, -np.inf]])
    assert entropy(batch).tolist() == [1.0, 0.0]


def test_the_update_works_on_a_batch_of_beliefs_row_by_row():
    log_b = np.log(np.array([[0.2, 0.3, 0.5], [0.6, 0.3, 0.1]]))
    potential = np.array([0.9, 0.1, 0.9])
    batch = update_log_belief(log_b, potential, 2.0)
    for row, updated in zip(log_b, batch, strict=True):
        assert np.allclose(updated, update_log_belief(row, potential, 2.0))
        assert np.exp(updated).sum() == pytest.approx(1.0)


def test_the_beta_messages_say_what_is_allowed():
    with pytest.raises(ValueError, match=r"^beta must be positive, got 0.0$"):
        check_beta(0.0, allow_infinite=True)
    with pytest.raises(ValueError, match=r"^beta must be positive and finite, got inf$"):
        check_beta(float("inf"), allow_infinite=False)


def test_the_threshold_counts_the_tolerances_own_edge_as_a_best_action():
    # Best-case rewards exactly 1e-9 apart (a game whose arrays give them exactly).
    game = one_step_game(human_rewards=[1.0, 1.0 - 1e-9, 0.0])
    assert potentials(game, 0.9)[0, 0].tolist() == [0.9, 0.9, pytest.approx(0.1)]
