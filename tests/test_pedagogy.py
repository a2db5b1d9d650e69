import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.domains.decluttering import (
    PRESETS,
    DeclutterConfig,
    ObjectType,
    declutter_game,
    dishwasher_game,
    distinct_permutations,
    sample_configuration,
)
from study.humans import optimistic_human, pedagogic_human
from study.interaction import interact
from study.pedagogy import PragPedSolution
from study.planning import backward_induction
from study.robots.base import Step
from study.robots.bayesian import bal
from study.robots.pragped import pragped
from tests.strategies import declutter_cases


def _softmax(x, available, beta):
    x = np.where(available, beta * x, -np.inf)
    w = np.exp(x - x.max())
    return w / w.sum()


def _naive(game, beta, t, s, b, learn=True):
    """The recursion of §9.3.1 item 3 written out node by node, with no sharing and no vectors.

    Returns (Q[θ][a_r][a_h], value[θ]) with the literal model inside the belief update, or with the
    belief held fixed when ``learn`` is false.
    """
    n_theta, A_r, A_h = game.n_hypotheses, game.n_robot_actions, game.n_human_actions
    if game.terminal[s] or t == game.horizon:
        return None, [0.0] * n_theta
    full = [
        backward_induction(game, game.expected_composite_reward[q], gamma=game.gamma) for q in range(n_theta)
    ]
    Q = [[[0.0] * A_h for _ in range(A_r)] for _ in range(n_theta)]
    for a_r in range(A_r):
        for a_h in range(A_h):
            if not (game.available_robot[s, a_r] and game.available_human[s, a_h]):
                continue
            literal = [
                _softmax(full[q][t, s, a_r], game.available_human[s], beta)[a_h] if learn else 1.0
                for q in range(n_theta)
            ]
            child = np.array([b[q] * literal[q] for q in range(n_theta)])
            child = child / child.sum()
            for s2 in range(game.n_states):
                p = game.T[s, a_r, a_h, s2]
                if p == 0:
                    continue
                _, v = _naive(game, beta, t + 1, s2, child, learn)
                for q in range(n_theta):
                    Q[q][a_r][a_h] += p * game.gamma * v[q]
            for q in range(n_theta):
                Q[q][a_r][a_h] += game.expected_composite_reward[q, s, a_r, a_h]
    scores, expected = [], []
    for a_r in range(A_r):
        per_theta = []
        for q in range(n_theta):
            pi = _softmax(np.array(Q[q][a_r]), game.available_human[s], beta)
            per_theta.append(sum(pi[a] * Q[q][a_r][a] for a in range(A_h)))
        expected.append(per_theta)
        scores.append(
            sum(b[q] * per_theta[q] for q in range(n_theta)) if game.available_robot[s, a_r] else -np.inf
        )
    best = [a for a in range(A_r) if scores[a] >= max(scores) - 1e-9]
    value = [sum(expected[a][q] for a in best) / len(best) for q in range(n_theta)]
    return Q, value


LIGHT = ObjectType("light", heavy=False, fragile=False)
HEAVY = ObjectType("heavy", heavy=True, fragile=False)


@pytest.mark.parametrize("horizon", [1, 2, 3])
@pytest.mark.parametrize("types", [(LIGHT, LIGHT), (HEAVY, LIGHT)])
def test_exact_recursion_matches_a_naive_tree_evaluation(horizon, types):
    config = DeclutterConfig((6.0, 2.0), (3.0, 5.0), (1, 1), distinct_permutations((6.0, 2.0)))
    preset = dataclasses.replace(PRESETS["paper"], horizon=horizon)
    game = declutter_game(config, preset=preset, types=types)
    solution = PragPedSolution(game, beta=1.0, lookahead=None)
    belief = np.array([0.3, 0.7])
    node = solution.node(0, game.initial_state, belief)
    Q, value = _naive(game, 1.0, 0, game.initial_state, belief)
    available = game.available_joint[game.initial_state]
    assert np.allclose(node.Q[:, available], np.array(Q)[:, available])
    assert np.allclose(node.value, value)


def test_a_lookahead_as_long_as_the_round_is_the_exact_solution():
    game = dataclasses.replace(dishwasher_game(), horizon=4)
    exact = PragPedSolution(game, lookahead=None).node(0, game.initial_state, np.array([0.5, 0.5]))
    deep = PragPedSolution(game, lookahead=4).node(0, game.initial_state, np.array([0.5, 0.5]))
    assert np.allclose(exact.Q, deep.Q) and np.allclose(exact.value, deep.value)


@pytest.mark.parametrize("types", [(LIGHT, LIGHT), (HEAVY, LIGHT)])
def test_lookahead_zero_is_the_naive_tree_with_the_belief_held_fixed(types):
    config = DeclutterConfig((6.0, 2.0), (3.0, 5.0), (1, 1), distinct_permutations((6.0, 2.0)))
    game = declutter_game(config, preset=dataclasses.replace(PRESETS["paper"], horizon=3), types=types)
    belief = np.array([0.3, 0.7])
    node = PragPedSolution(game, lookahead=0).node(0, game.initial_state, belief)
    Q, value = _naive(game, 1.0, 0, game.initial_state, belief, learn=False)
    available = game.available_joint[game.initial_state]
    assert np.allclose(node.Q[:, available], np.array(Q)[:, available])
    assert np.allclose(node.value, value)
    learned = PragPedSolution(game, lookahead=None).node(0, game.initial_state, belief)
    assert not np.allclose(learned.Q, node.Q)


@given(declutter_cases(max_count=1), st.sampled_from([float("inf"), 1.0, 3.0]), st.integers(0, 2**31 - 1))
def test_pedagogic_human_is_a_distribution_over_its_actions(case, beta, seed):
    game, config, _, preset = case
    human = pedagogic_human(game, config.true_hypothesis, beta=beta, may_noop=preset.humans_may_noop)
    state = human.start_round(human.initial_state())
    rng = np.random.default_rng(seed)
    s = game.initial_state
    for _ in range(3):
        if game.terminal[s]:
            break
        p = human.policy(state, s)
        assert p.sum() == pytest.approx(1.0)
        assert np.all(p >= 0) and np.all(p[~game.available_human[s]] == 0)
        a_h = int(rng.choice(game.n_human_actions, p=p))
        a_r = int(rng.choice(np.flatnonzero(game.available_robot[s])))
        s2 = int(np.argmax(game.T[s, a_r, a_h]))
        state = human.observe(state, Step(s, a_r, a_h, s2))
        assert np.exp(state.log_belief).sum() == pytest.approx(1.0)
        s = s2


def test_robot_updates_with_the_pedagogic_likelihood():
    game = dishwasher_game()
    robot = pragped(game)
    state = robot.start_round(robot.initial_state())
    s = game.initial_state
    node = robot.solution.node(0, s, state.belief)
    after = robot.observe(state, Step(s, 1, 0, int(np.argmax(game.T[s, 1, 0]))))
    expected = state.belief * node.policy[:, 1, 0]
    assert np.allclose(after.belief, expected / expected.sum())
    # The human of Figure 6 takes the cup while the robot takes a bowl: evidence for "cup 10".
    assert after.belief[0] > 0.5


def test_prag_ped_assumes_the_human_follows_its_move():
    # Prag-Ped's human observes the robot's action first (§9.3.2 item 3): given the robot's choice of
    # a heavy object, its predicted human joins it, whatever the hypothesis.
    config = DeclutterConfig((6.0, 2.0), (2.0, 6.0), (1, 1), distinct_permutations((6.0, 2.0)))
    game = declutter_game(config, preset=PRESETS["paper"], types=(HEAVY, HEAVY))
    node = PragPedSolution(game).node(0, game.initial_state, np.array([0.5, 0.5]))
    for a_r in (0, 1):
        assert np.all(node.policy[:, a_r, :].argmax(axis=1) == a_r)


def test_invalid_parameters():
    game = dishwasher_game()
    with pytest.raises(ValueError, match="beta must be positive and finite"):
        pragped(game, beta=float("inf"))
    with pytest.raises(ValueError, match="lookahead"):
        PragPedSolution(game, lookahead=-1)
    with pytest.raises(ValueError, match="step 21"):
        PragPedSolution(game).node(21, game.initial_state, np.array([0.5, 0.5]))
    with pytest.raises(ValueError, match="another game"):
        pedagogic_human(game, 0, solution=PragPedSolution(dishwasher_game()))


def _final_round(make_robot, preset, n=20):
    final = []
    for i in range(n):
        config = sample_configuration(np.random.default_rng(i), preset)
        game = declutter_game(config, preset=preset)
        theta = config.true_hypothesis
        robot = make_robot(game)
        solution = robot.solution if hasattr(robot, "solution") else None
        human = pedagogic_human(game, theta, may_noop=preset.humans_may_noop, solution=solution)
        result = interact(game, theta, robot, human, rounds=6, rng=np.random.default_rng(500 + i))
        final.append(result.fractions[-1])
    return float(np.mean(final))


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason=(
        "not reproduced under the paper's reading: Prag-Ped assumes the human sees its move and follows, "
        "the pedagogic human cannot and averages over robot moves, and heavy lifts deadlock when their "
        "preferred objects differ (20 paper-preset configurations, final round: Prag-Ped 0.895, BaL 0.992)"
    ),
)
def test_paper_claim_prag_ped_beats_bal_with_a_rational_pedagogic_human():
    preset = PRESETS["paper"]
    assert _final_round(pragped, preset) > _final_round(lambda g: bal(g, beta=preset.robot_beta), preset)


def test_prag_ped_and_bal_with_the_optimistic_human_share_the_interface():
    game = dishwasher_game()
    for robot in (pragped(game), bal(game)):
        result = interact(game, 0, robot, optimistic_human(game, 0), rounds=2, rng=np.random.default_rng(0))
        assert np.all((result.fractions >= 0) & (result.fractions <= 1))
