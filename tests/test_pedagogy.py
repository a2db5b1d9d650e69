import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.choice import TIE_TOLERANCE, tied_best
from study.domains.decluttering import (
    PRESETS,
    DeclutterConfig,
    ObjectType,
    declutter_game,
    dishwasher_game,
    distinct_permutations,
    sample_configuration,
)
from study.game import ICPLGame
from study.humans import pedagogic_human
from study.interaction import interact
from study.pedagogy import DEFAULT_LOOKAHEAD, PragPedSolution, robot_marginal
from study.robots.base import Step
from study.robots.bayesian import bal
from study.robots.pragped import pragped
from tests import naive
from tests.strategies import declutter_cases, random_games

MODELS = ("conditioned", "marginal")


def assert_node_matches(node, naive_node, game, s):
    Q, policy, scores, value = naive_node
    for q in range(game.n_hypotheses):
        for (a_r, a_h), v in Q[q].items():
            assert node.Q[q, a_r, a_h] == pytest.approx(v, abs=1e-9)
            assert node.policy[q, a_r, a_h] == pytest.approx(policy[q][a_r][a_h], abs=1e-12)
    assert np.allclose(node.robot_scores, scores, atol=1e-9)
    assert np.allclose(node.value, value, atol=1e-9)


LIGHT = ObjectType("light", heavy=False, fragile=False)
HEAVY = ObjectType("heavy", heavy=True, fragile=False)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("horizon", [1, 2, 3])
@pytest.mark.parametrize("types", [(LIGHT, LIGHT), (HEAVY, LIGHT)])
def test_exact_recursion_matches_a_naive_tree_evaluation(horizon, types, model):
    config = DeclutterConfig((6.0, 2.0), (3.0, 5.0), (1, 1), distinct_permutations((6.0, 2.0)))
    preset = dataclasses.replace(PRESETS["paper"], horizon=horizon)
    game = declutter_game(config, preset=preset, types=types)
    solution = PragPedSolution(game, beta=1.0, lookahead=None, pedagogic_model=model)
    belief = [0.3, 0.7]
    node = solution.node(0, game.initial_state, np.array(belief))
    assert_node_matches(
        node, naive.pedagogic_node(game, 1.0, 0, game.initial_state, belief, model), game, game.initial_state
    )


@given(
    st.one_of(
        declutter_cases(max_types=2, max_count=1, horizon=3).map(lambda case: case[0]),
        random_games(max_states=3, max_actions=2, max_hypotheses=2),
    ),
    st.sampled_from(MODELS),
    st.sampled_from([1.0, 5.0]),
    st.integers(0, 2**31 - 1),
)
def test_exact_recursion_matches_the_naive_tree_on_random_games(game, model, beta, seed):
    rng = np.random.default_rng(seed)
    belief = list(rng.dirichlet(np.ones(game.n_hypotheses)))
    t = int(rng.integers(game.horizon))
    solution = PragPedSolution(game, beta=beta, lookahead=None, pedagogic_model=model)
    literal = [naive.literal_q(game, q) for q in range(game.n_hypotheses)]
    for s in np.flatnonzero(~game.terminal):
        node = solution.node(t, int(s), np.array(belief))
        assert_node_matches(
            node, naive.pedagogic_node(game, beta, t, int(s), belief, model, literal=literal), game, s
        )


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lookahead", [1, 2, 3])
def test_a_lookahead_of_k_follows_the_belief_k_levels_down_the_naive_tree(lookahead, model):
    config = DeclutterConfig((6.0, 2.0), (3.0, 5.0), (1, 2), distinct_permutations((6.0, 2.0)))
    game = declutter_game(
        config, preset=dataclasses.replace(PRESETS["paper"], horizon=4), types=(HEAVY, LIGHT)
    )
    s, belief = game.initial_state, [0.3, 0.7]
    node = PragPedSolution(game, lookahead=lookahead, pedagogic_model=model).node(0, s, np.array(belief))
    expected = naive.pedagogic_node(game, 1.0, 0, s, belief, model, depth=lookahead)
    assert_node_matches(node, expected, game, s)
    if lookahead < 3:  # here the k-th level of learning changes the root's scores
        shallower = naive.pedagogic_node(game, 1.0, 0, s, belief, model, depth=lookahead - 1)
        assert not np.allclose(expected[2], shallower[2], atol=1e-9)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("lookahead", [None, 1])
def test_a_sharp_pedagogic_human_matches_the_naive_tree_where_unshifted_exponents_overflow(lookahead, model):
    # β = 60 on the dishwasher's rewards puts β Q in the hundreds: exp overflows (or every weight
    # of a row underflows to 0) unless each row of the Boltzmann rule is shifted by its own maximum.
    game = dataclasses.replace(dishwasher_game(), horizon=3)
    s, belief = game.initial_state, [0.3, 0.7]
    depth = game.horizon if lookahead is None else lookahead
    node = PragPedSolution(game, beta=60.0, lookahead=lookahead, pedagogic_model=model).node(
        0, s, np.array(belief)
    )
    assert np.isfinite(node.Q).all() and np.isfinite(node.policy).all()
    assert_node_matches(node, naive.pedagogic_node(game, 60.0, 0, s, belief, model, depth=depth), game, s)


def test_a_lookahead_as_long_as_the_round_is_the_exact_solution():
    game = dataclasses.replace(dishwasher_game(), horizon=4)
    exact = PragPedSolution(game, lookahead=None).node(0, game.initial_state, np.array([0.5, 0.5]))
    deep = PragPedSolution(game, lookahead=4).node(0, game.initial_state, np.array([0.5, 0.5]))
    assert np.allclose(exact.Q, deep.Q) and np.allclose(exact.value, deep.value)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("types", [(LIGHT, LIGHT), (HEAVY, LIGHT)])
def test_lookahead_zero_is_the_naive_tree_with_the_belief_held_fixed(types, model):
    config = DeclutterConfig((6.0, 2.0), (3.0, 5.0), (1, 1), distinct_permutations((6.0, 2.0)))
    game = declutter_game(config, preset=dataclasses.replace(PRESETS["paper"], horizon=3), types=types)
    belief = [0.3, 0.7]
    s = game.initial_state
    node = PragPedSolution(game, lookahead=0, pedagogic_model=model).node(0, s, np.array(belief))
    assert_node_matches(node, naive.pedagogic_node(game, 1.0, 0, s, belief, model, learn=False), game, s)
    if model == "conditioned":  # here, what the robot learns changes what it does next
        learned = PragPedSolution(game, lookahead=None).node(0, s, np.array(belief))
        assert not np.allclose(learned.Q, node.Q)


@pytest.mark.parametrize("model", MODELS)
def test_lookahead_one_follows_the_belief_one_level_and_holds_it_below(model):
    config = DeclutterConfig((6.0, 2.0), (3.0, 5.0), (1, 1), distinct_permutations((6.0, 2.0)))
    game = declutter_game(
        config, preset=dataclasses.replace(PRESETS["paper"], horizon=3), types=(HEAVY, LIGHT)
    )
    s, belief = game.initial_state, [0.3, 0.7]
    literal = [naive.literal_q(game, q) for q in range(2)]
    node = PragPedSolution(game, lookahead=1, pedagogic_model=model).node(0, s, np.array(belief))
    # One level of the naive tree with its children solved with the belief held fixed.
    Q = [{} for _ in range(2)]
    for a_r in naive.robot_actions(game, s):
        for a_h in naive.human_actions(game, s):
            likelihood = [
                naive.human_model(game, literal[q][0][s], s, 1.0, model)[a_r][a_h] for q in range(2)
            ]
            child = [b * lik for b, lik in zip(belief, likelihood, strict=True)]
            child = [c / sum(child) for c in child]
            for q in range(2):
                Q[q][(a_r, a_h)] = naive.expected_composite(game, q, s, a_r, a_h)
            for s2, p in naive.successors(game, s, a_r, a_h):
                if not game.terminal[s2]:
                    value = naive.pedagogic_node(game, 1.0, 1, s2, child, model, learn=False)[3]
                    for q in range(2):
                        Q[q][(a_r, a_h)] += game.gamma * p * value[q]
    for q in range(2):
        for key, v in Q[q].items():
            assert node.Q[q, key[0], key[1]] == pytest.approx(v, abs=1e-9)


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


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("human_beta", [float("inf"), 2.0])
def test_a_round_of_prag_ped_and_the_pedagogic_human_reads_the_node_of_each_step(model, human_beta):
    # Robot and human share one exact solution; at every step both must read the node of that
    # step (t steps taken) at the belief the robot holds, and update it with the pedagogic likelihood.
    config = DeclutterConfig((6.0, 2.0), (3.0, 5.0), (1, 2), distinct_permutations((6.0, 2.0)))
    game = declutter_game(
        config, preset=dataclasses.replace(PRESETS["paper"], horizon=3), types=(HEAVY, LIGHT)
    )
    theta = config.true_hypothesis
    solution = PragPedSolution(game, beta=1.0, lookahead=None, pedagogic_model=model)
    robot = pragped(game, lookahead=None, solution=solution, pedagogic_model=model)
    human = pedagogic_human(game, theta, beta=human_beta, solution=solution)
    literal = [naive.literal_q(game, q) for q in range(game.n_hypotheses)]
    rng = np.random.default_rng(3)
    robot_state, human_state = (
        robot.start_round(robot.initial_state()),
        human.start_round(human.initial_state()),
    )
    belief, s = [0.5, 0.5], game.initial_state
    for t in range(game.horizon):
        if game.terminal[s]:
            break
        Q, policy, scores, _ = naive.pedagogic_node(game, 1.0, t, s, belief, model, literal=literal)
        decision = robot.decide(robot_state, s)
        assert np.allclose(decision.scores, scores, atol=1e-9)
        assert decision.action in naive.tied_best(scores)
        robots = naive.robot_actions(game, s)
        mean = {
            a: sum(Q[theta][(a_r, a)] for a_r in robots) / len(robots) for a in naive.choices(game, s, True)
        }
        expected = naive.boltzmann(mean, human_beta)
        p = human.policy(human_state, s)
        assert all(
            p[a] == pytest.approx(expected.get(a, 0.0), abs=1e-12) for a in range(game.n_human_actions)
        )
        a_h = int(rng.choice(game.n_human_actions, p=p))
        step = Step(s, decision.action, a_h, int(np.argmax(game.T[s, decision.action, a_h])))
        robot_state, human_state = robot.observe(robot_state, step), human.observe(human_state, step)
        belief = [b * policy[q][decision.action][a_h] for q, b in enumerate(belief)]
        belief = [b / sum(belief) for b in belief]
        assert np.allclose(robot_state.belief, belief, atol=1e-12)
        assert np.allclose(human_state.belief, belief, atol=1e-12)
        s = step.next_state


def test_under_the_marginal_reading_the_robots_likelihood_is_the_pedagogic_humans_policy():
    config = DeclutterConfig((6.0, 2.0), (2.0, 6.0), (1, 1), distinct_permutations((6.0, 2.0)))
    game = declutter_game(config, preset=PRESETS["paper"], types=(HEAVY, HEAVY))
    solution = PragPedSolution(game, beta=3.0, lookahead=1, pedagogic_model="marginal")
    node = solution.node(0, game.initial_state, np.array([0.5, 0.5]))
    for theta in range(2):
        human = pedagogic_human(game, theta, beta=3.0, solution=solution)
        p = human.policy(human.start_round(human.initial_state()), game.initial_state)
        for a_r in np.flatnonzero(game.available_robot[game.initial_state]):
            assert np.allclose(node.policy[theta, a_r], p, atol=1e-12)
    # Under the conditioned reading they differ: the robot reads a human who follows its move.
    conditioned = PragPedSolution(game, beta=3.0, lookahead=1).node(
        0, game.initial_state, np.array([0.5, 0.5])
    )
    assert not np.allclose(conditioned.policy[:, 0], conditioned.policy[:, 1])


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
    node = PragPedSolution(game, lookahead=1).node(0, game.initial_state, np.array([0.5, 0.5]))
    for a_r in (0, 1):
        assert np.all(node.policy[:, a_r, :].argmax(axis=1) == a_r)
    # Under the marginal reading the predicted human does not depend on the robot's move.
    marginal = PragPedSolution(game, lookahead=1, pedagogic_model="marginal").node(
        0, game.initial_state, np.array([0.5, 0.5])
    )
    assert np.allclose(marginal.policy[:, 0], marginal.policy[:, 1])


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
    with pytest.raises(ValueError, match="pedagogic_model must be one of"):
        PragPedSolution(game, pedagogic_model="psychic")
    with pytest.raises(ValueError, match="another game, beta, lookahead or model"):
        pragped(game, solution=PragPedSolution(game, pedagogic_model="marginal"))


def _final_round(make_robot, preset, model, beta, n=20):
    """Mean final-round % of optimal and stalled rounds with a rational pedagogic human read by ``model``."""
    final, stalled = [], 0
    for i in range(n):
        config = sample_configuration(np.random.default_rng(i), preset)
        game = declutter_game(config, preset=preset)
        theta = config.true_hypothesis
        solution = PragPedSolution(game, beta, 1, model)
        robot = make_robot(game, beta, solution)
        human = pedagogic_human(game, theta, may_noop=preset.humans_may_noop, solution=solution)
        result = interact(game, theta, robot, human, rounds=6, rng=np.random.default_rng(500 + i))
        final.append(result.fractions[-1])
        stalled += sum(not r.ended for r in result.rounds)
    return float(np.mean(final)), stalled


def _pragped(game, beta, solution):
    return pragped(game, beta=beta, solution=solution, pedagogic_model=solution.pedagogic_model)


def _bal(game, beta, solution):
    return bal(game, beta=beta)


@pytest.mark.slow
def test_prag_ped_ties_bal_with_a_rational_pedagogic_human_only_when_it_reads_the_human_it_meets():
    # The paper (Figs. 2, 3): Prag-Ped outperforms the others with the pedagogic human. Not so when
    # Prag-Ped reads a human who follows its move (the conditioned reading) while the pedagogic human
    # marginalises it: on heavy objects the two insist on different choices until the 21-step cut
    # (20 paper-preset configurations, final round: Prag-Ped 0.891, BaL 0.992, 12 stalled rounds).
    # Read consistently (the marginal policy for the human's acting and the robot's learning) and with
    # the sharper model β = 5 it ties BaL (0.994 against 0.995) and stalls less; it does not beat it.
    preset = PRESETS["paper"]
    conditioned, conditioned_stalls = _final_round(_pragped, preset, "conditioned", 1.0)
    baseline, _ = _final_round(_bal, preset, "conditioned", 1.0)
    assert conditioned < baseline - 0.05
    marginal, marginal_stalls = _final_round(_pragped, preset, "marginal", 5.0)
    baseline_5, _ = _final_round(_bal, preset, "marginal", 5.0)
    assert abs(marginal - baseline_5) < 0.01
    assert marginal_stalls < conditioned_stalls


def test_robot_marginal_is_the_mean_over_the_available_robot_actions():
    Q = np.arange(2 * 3 * 2, dtype=float).reshape(2, 3, 2) ** 1.5  # [s, a_r, a_h]
    available = np.array([[True, False, True], [True, True, True]])  # [s, a_r]
    # The batched layout [n, θ, a_h, a_r, s], with one n and one θ.
    mean = robot_marginal(Q.transpose(2, 1, 0)[None, None], available.T)[0, 0].transpose(2, 1, 0)
    assert mean.shape == (2, 1, 2)
    assert np.allclose(mean[0, 0], (Q[0, 0] + Q[0, 2]) / 2) and np.allclose(mean[1, 0], Q[1].mean(axis=0))


def test_the_factories_defaults_are_the_documented_ones():
    game = dishwasher_game()
    robot = pragped(game)
    assert (robot.name, robot.beta, robot.lookahead, robot.seed, robot.pedagogic_model) == (
        "Prag-Ped",
        1.0,
        DEFAULT_LOOKAHEAD,
        0,
        "conditioned",
    )
    assert (robot.solution.beta, robot.solution.lookahead, robot.solution.pedagogic_model) == (
        1.0,
        1,
        "conditioned",
    )
    marginal = pragped(game, pedagogic_model="marginal", beta=2.0, lookahead=None)
    assert (marginal.solution.beta, marginal.solution.lookahead, marginal.solution.pedagogic_model) == (
        2.0,
        None,
        "marginal",
    )
    human = pedagogic_human(game, 1)
    assert (human.name, human.theta, human.beta, human.may_noop) == ("pedagogic", 1, float("inf"), True)
    assert (human.solution.beta, human.solution.lookahead, human.solution.pedagogic_model) == (
        1.0,
        1,
        "conditioned",
    )
    other = pedagogic_human(game, 0, model_beta=3.0, lookahead=2, pedagogic_model="marginal")
    assert (other.solution.beta, other.solution.lookahead, other.solution.pedagogic_model) == (
        3.0,
        2,
        "marginal",
    )
    start = human.initial_state()
    assert np.allclose(start.belief, 0.5) and start.clock.round_index == -1
    assert np.allclose(human.start_round(start).log_belief, start.log_belief)


def test_prag_ped_explains_its_decision_and_breaks_ties_by_its_seed_and_clock():
    # Two light objects worth the same to everyone: the robot's options are tied.
    config = DeclutterConfig((5.0, 5.0), (5.0, 5.0), (1, 1), ((5.0, 5.0),))
    game = declutter_game(config, preset=PRESETS["paper"], types=(LIGHT, LIGHT))
    state = pragped(game).start_round(pragped(game).initial_state())
    s = game.initial_state
    decisions = [pragped(game, seed=k).decide(state, s) for k in range(30)]
    node = pragped(game).solution.node(0, s, state.belief)
    tied = set(tied_best(node.robot_scores))
    assert len(tied) == 2
    assert {d.action for d in decisions} == tied  # some seeds pick each of the tied actions
    assert [d.action for d in decisions] == [pragped(game, seed=k).decide(state, s).action for k in range(30)]
    for d in decisions:
        assert np.array_equal(d.scores, node.robot_scores)
        assert np.array_equal(d.belief, state.belief)
        assert np.allclose(d.predicted_human, state.belief @ node.policy[:, d.action, :])
    later = dataclasses.replace(state, clock=dataclasses.replace(state.clock, round_index=1))
    assert [pragped(game, seed=k).decide(later, s).action for k in range(30)] != [d.action for d in decisions]


@pytest.mark.parametrize("model", MODELS)
def test_the_robots_best_response_in_the_recursion_counts_a_tie_at_the_tolerance_edge(model):
    # One step, two robot actions, one human action. Under θ0 robot action 1 is worth exactly
    # TIE_TOLERANCE less than action 0; under θ1 it is worth 10 and action 0 nothing. With the belief
    # on θ0 the two actions are tied by the rule every rational agent uses (study.choice, the edge
    # included), so the value the pedagogic human expects is their mean under each hypothesis.
    T = np.zeros((2, 2, 1, 2))
    T[..., 1] = 1.0
    R_human = np.zeros((2, *T.shape))
    R_human[0, 0, :, 0, 1] = (1.0, 1.0 - TIE_TOLERANCE)
    R_human[1, 0, 1, 0, 1] = 10.0
    game = ICPLGame(
        name="tie edge",
        T=T,
        R_task=np.zeros_like(T),
        R_robot=np.zeros_like(T),
        R_human=R_human,
        available_robot=np.ones((2, 2), dtype=bool),
        available_human=np.ones((2, 1), dtype=bool),
        terminal=np.array([False, True]),
        initial_state=0,
        horizon=1,
        robot_actions=("r0", "r1"),
        human_actions=("h0",),
        state_names=("start", "end"),
        hypothesis_names=("θ0", "θ1"),
    )
    belief = [1.0, 0.0]
    node = PragPedSolution(game, beta=1.0, lookahead=None, pedagogic_model=model).node(0, 0, np.array(belief))
    assert node.robot_scores.tolist() == [1.0, 1.0 - TIE_TOLERANCE]
    assert tied_best(node.robot_scores).tolist() == [0, 1]
    assert node.value.tolist() == pytest.approx([1.0 - TIE_TOLERANCE / 2, 5.0], abs=1e-12)
    assert_node_matches(node, naive.pedagogic_node(game, 1.0, 0, 0, belief, model), game, 0)


@pytest.mark.parametrize("model", MODELS)
def test_the_recursion_sums_over_every_successor_of_a_stochastic_transition(model):
    # From the start, every joint action leads to one of two middle states with probability 1/2
    # each; from either, to the end. The continuation is the expectation over both successors.
    T = np.zeros((4, 2, 2, 4))
    T[0, ..., 1] = T[0, ..., 2] = 0.5
    T[1:, ..., 3] = 1.0
    live = np.array([1.0, 1.0, 1.0, 0.0])[:, None, None, None]
    values = np.arange(64.0).reshape(4, 2, 2, 4)
    R_human = np.stack([values % 5, values % 3]) * live
    game = ICPLGame(
        name="stochastic",
        T=T,
        R_task=np.ones_like(T) * live,
        R_robot=np.zeros_like(T),
        R_human=R_human,
        available_robot=np.ones((4, 2), dtype=bool),
        available_human=np.ones((4, 2), dtype=bool),
        terminal=np.array([False, False, False, True]),
        initial_state=0,
        horizon=2,
        robot_actions=("r0", "r1"),
        human_actions=("h0", "h1"),
        state_names=("start", "left", "right", "end"),
        hypothesis_names=("θ0", "θ1"),
    )
    belief = [0.4, 0.6]
    for lookahead in (0, 1, None):
        solution = PragPedSolution(game, beta=1.0, lookahead=lookahead, pedagogic_model=model)
        node = solution.node(0, 0, np.array(belief))
        assert_node_matches(
            node, naive.pedagogic_node(game, 1.0, 0, 0, belief, model, depth=lookahead), game, 0
        )


def test_prag_ped_and_the_pedagogic_human_reject_what_they_cannot_use():
    game = dishwasher_game()
    with pytest.raises(ValueError, match="start_round must be called before decide"):
        pragped(game).decide(pragped(game).initial_state(), game.initial_state)
    with pytest.raises(ValueError, match="seed must be non-negative, got -1"):
        pragped(game, seed=-1)
    for theta in (-1, 2):
        with pytest.raises(ValueError, match=f"theta {theta} is not a hypothesis index in \\[0, 2\\)"):
            pedagogic_human(game, theta)
    solution = PragPedSolution(game, lookahead=1)
    end = int(np.flatnonzero(game.terminal)[0])
    with pytest.raises(ValueError, match=f"human action 0 is not available in state {end}"):
        solution.update_log_belief(np.log([0.5, 0.5]), 0, end, 2, 0)
