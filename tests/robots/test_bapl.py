"""BaPL against naive implementations of its definition (``study/belief_planning.py``).

The reference below walks every belief trajectory one node at a time, with the belief updated by
``study.birl.update_log_belief`` (Algorithm 1) at each observed human action, plain loops over
hypotheses, actions and next states, and the Eq. 5 plan below the lookahead solved by loops.
It shares no code with the search it checks beyond the game's arrays and the BIRL update.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from study.belief_planning import BeliefSpacePlanner
from study.birl import potentials, update_log_belief
from study.choice import TIE_TOLERANCE
from study.domains.decluttering import PRESETS, declutter_game, dishwasher_game, sample_configuration
from study.domains.space_fortress import figure_11_game
from study.game import ICPLGame
from study.humans import optimistic_human
from study.interaction import interact
from study.planning import backward_induction
from study.robots.bapl import DEFAULT_LOOKAHEAD, bapl
from study.robots.base import RoundClock, Step
from study.robots.bayesian import BeliefState, bal
from study.robots.registry import ROBOTS, make_robot
from tests import naive
from tests.strategies import declutter_cases, random_belief

TOLERANCE = 1e-7


# -- the naive reference ------------------------------------------------------------------------


def human_model(game: ICPLGame, potential: np.ndarray, beta: float, theta: int, s: int) -> list[float]:
    """``π̂_h(a_h | s; θ) ∝ exp(β r(s, a_h | θ))`` over the available actions, by a loop."""
    weights = [
        np.exp(beta * potential[theta, s, a]) if game.available_human[s, a] else 0.0
        for a in range(game.n_human_actions)
    ]
    return [w / sum(weights) for w in weights]


def naive_plan_values(game: ICPLGame, belief: np.ndarray) -> np.ndarray:
    """``V[t, θ, s]``: Eq. 5's plan for ``belief`` (uniform among tied joint actions), valued under each θ."""
    H, S, n = game.horizon, game.n_states, game.n_hypotheses
    reward = game.expected_composite_reward
    V = np.zeros((H + 1, n, S))
    for t in reversed(range(H)):
        for s in range(S):
            joint = [
                (a_r, a_h)
                for a_r in range(game.n_robot_actions)
                for a_h in range(game.n_human_actions)
                if game.available_robot[s, a_r] and game.available_human[s, a_h]
            ]
            per_theta = {}
            for a_r, a_h in joint:
                per_theta[a_r, a_h] = [
                    reward[q, s, a_r, a_h]
                    + game.gamma * sum(game.T[s, a_r, a_h, s2] * V[t + 1, q, s2] for s2 in range(S))
                    for q in range(n)
                ]
            expected = {j: sum(belief[q] * v[q] for q in range(n)) for j, v in per_theta.items()}
            top = max(expected.values())
            chosen = [j for j, v in expected.items() if v >= top - 1e-9]
            for q in range(n):
                V[t, q, s] = sum(per_theta[j][q] for j in chosen) / len(chosen)
    return V


def naive_scores(
    game: ICPLGame,
    t: int,
    s: int,
    log_belief: np.ndarray,
    *,
    lam: float,
    beta: float,
    lookahead: int,
    rounds_after: int,
    learn: bool = True,
) -> np.ndarray:
    """The score of every robot action, walking every belief trajectory of ``lookahead`` steps."""
    potential = potentials(game, lam)
    n = game.n_hypotheses
    plans: dict[bytes, np.ndarray] = {}  # the plan of a belief, solved once

    def outer(t_: int, s_: int, lb: np.ndarray, ends: bool) -> tuple[np.ndarray, np.ndarray]:
        key = np.round(lb, 12).tobytes()
        if key not in plans:
            plans[key] = naive_plan_values(game, np.exp(lb))
        V = plans[key]
        U = np.zeros(n) if ends else V[t_, :, s_]
        return U, rounds_after * V[0, :, game.initial_state]

    def node(t_: int, s_: int, lb: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, dict]:
        """(U_θ, F_θ) of the node and its per-action parts."""
        if game.terminal[s_] or t_ == game.horizon:
            return (*outer(t_, s_, lb, True), {})
        if k == lookahead:
            return (*outer(t_, s_, lb, False), {})
        belief = np.exp(lb)
        parts = {}
        for a_r in range(game.n_robot_actions):
            if not game.available_robot[s_, a_r]:
                continue
            q_round, q_after = np.zeros(n), np.zeros(n)
            for a_h in range(game.n_human_actions):
                if not game.available_human[s_, a_h]:
                    continue
                child_lb = update_log_belief(lb, potential[:, s_, a_h], beta) if learn else lb
                for s2 in range(game.n_states):
                    p = game.T[s_, a_r, a_h, s2]
                    if p == 0:
                        continue
                    U, F, _ = node(t_ + 1, s2, child_lb, k + 1)
                    for q in range(n):
                        w = human_model(game, potential, beta, q, s_)[a_h]
                        q_round[q] += (
                            w * p * (game.expected_composite_reward[q, s_, a_r, a_h] + game.gamma * U[q])
                        )
                        q_after[q] += w * p * F[q]
            parts[a_r] = (q_round, q_after, float(belief @ (q_round + q_after)))
        top = max(v[2] for v in parts.values())
        chosen = [a for a, v in parts.items() if v[2] >= top - 1e-9]
        U = sum(parts[a][0] for a in chosen) / len(chosen)
        F = sum(parts[a][1] for a in chosen) / len(chosen)
        return U, F, parts

    _, _, parts = node(t, s, np.asarray(log_belief, dtype=float), 0)
    return np.array([parts[a][2] if a in parts else -np.inf for a in range(game.n_robot_actions)])


# -- tiny games ---------------------------------------------------------------------------------


@st.composite
def tiny_games(draw: st.DrawFn, ties: bool = True) -> ICPLGame:
    """A random ICPL game with stochastic transitions, 3-4 states (one terminal) and 2-3 hypotheses.

    With ``ties`` rewards are rounded to tenths, so that tied values (and the rules for them) occur.
    """
    S = draw(st.integers(3, 4))
    A_r, A_h, n_theta = draw(st.integers(2, 3)), draw(st.integers(2, 3)), draw(st.integers(2, 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    T = rng.dirichlet(np.ones(S) * 0.5, size=(S, A_r, A_h))
    T[S - 1] = 0.0
    T[S - 1, :, :, S - 1] = 1.0
    reward = rng.normal(size=(S, A_r, A_h, S)).round(1 if ties else 12)
    R_human = rng.normal(size=(n_theta, S, A_r, A_h, S)).round(1 if ties else 12) * 3
    reward[S - 1] = 0.0
    R_human[:, S - 1] = 0.0
    available_robot = rng.random((S, A_r)) < 0.8
    available_human = rng.random((S, A_h)) < 0.8
    available_robot[:, 0] = available_human[:, 0] = True
    return ICPLGame(
        name="tiny",
        T=T,
        R_task=reward,
        R_robot=np.zeros_like(reward),
        R_human=R_human,
        available_robot=available_robot,
        available_human=available_human,
        terminal=np.arange(S) == S - 1,
        initial_state=0,
        horizon=draw(st.integers(1, 4)),
        robot_actions=tuple(f"r{a}" for a in range(A_r)),
        human_actions=tuple(f"h{a}" for a in range(A_h)),
        state_names=tuple(f"s{i}" for i in range(S)),
        hypothesis_names=tuple(f"θ{q}" for q in range(n_theta)),
        gamma=draw(st.sampled_from([0.9, 1.0])),
    )


@settings(max_examples=40, deadline=None)
@given(
    tiny_games(),
    st.integers(1, 3),
    st.integers(0, 2),
    st.sampled_from([0.6, 0.9, 1.0]),
    st.sampled_from([1.0, 5.0]),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_values_equal_a_brute_force_walk_over_every_belief_trajectory(
    game, lookahead, rounds_after, lam, beta, learn, seed
):
    rng = np.random.default_rng(seed)
    log_belief = random_belief(rng, game.n_hypotheses)
    s = int(rng.choice(np.flatnonzero(~game.terminal)))
    t = int(rng.integers(game.horizon))
    robot = bapl(game, lam=lam, beta=beta, lookahead=lookahead)
    values = robot.planner.root_values(t, s, log_belief, rounds_after=rounds_after, learn=learn)
    expected = naive_scores(
        game,
        t,
        s,
        log_belief,
        lam=lam,
        beta=beta,
        lookahead=lookahead,
        rounds_after=rounds_after,
        learn=learn,
    )
    np.testing.assert_allclose(values.scores, expected, atol=TOLERANCE)
    frozen = naive_scores(
        game,
        t,
        s,
        log_belief,
        lam=lam,
        beta=beta,
        lookahead=lookahead,
        rounds_after=rounds_after,
        learn=False,
    )
    np.testing.assert_allclose(values.frozen, frozen, atol=TOLERANCE)
    np.testing.assert_allclose(values.this_round + values.rounds_after, values.scores, atol=TOLERANCE)


@pytest.mark.parametrize("lookahead", [1, 2, 3])
def test_values_equal_the_brute_force_walk_on_the_dishwasher_and_figure_11(lookahead):
    for game in (dishwasher_game(), figure_11_game()):
        robot = bapl(game, lookahead=lookahead, rounds=3)
        state = robot.start_round(robot.initial_state())
        decision = robot.decide(state, game.initial_state)
        kwargs = {"lam": 0.9, "beta": 1.0, "lookahead": lookahead, "rounds_after": 2}
        expected = naive_scores(game, 0, game.initial_state, state.log_belief, **kwargs)
        np.testing.assert_allclose(decision.scores, expected, atol=TOLERANCE)
        frozen = naive_scores(game, 0, game.initial_state, state.log_belief, **kwargs, learn=False)
        finite = np.isfinite(expected)
        learning = expected[finite] - frozen[finite]
        np.testing.assert_allclose(decision.learning_value[finite], learning, atol=TOLERANCE)
        assert np.all(np.isneginf(decision.learning_value[~finite]))


@settings(max_examples=15, deadline=None)
@given(declutter_cases(max_types=2, max_count=2, horizon=4), st.integers(0, 2**32 - 1))
def test_values_equal_the_brute_force_walk_on_small_decluttering_games(case, seed):
    game, _, _, _ = case
    rng = np.random.default_rng(seed)
    if game.terminal[game.initial_state]:
        return
    log_belief = random_belief(rng, game.n_hypotheses)
    robot = bapl(game, lookahead=2)
    values = robot.planner.root_values(1, game.initial_state, log_belief, rounds_after=1)
    expected = naive_scores(
        game, 1, game.initial_state, log_belief, lam=0.9, beta=1.0, lookahead=2, rounds_after=1
    )
    np.testing.assert_allclose(values.scores, expected, atol=TOLERANCE)


def test_the_plan_below_the_lookahead_is_eq_5s():
    """``Σ_θ b(θ) V_θ`` of the plan is the value of Eq. 5's backward induction under ``b``."""
    from study.belief_planning import plan_values
    from study.planning import belief_expected_reward

    rng = np.random.default_rng(3)
    preset = PRESETS["paper"]
    game = declutter_game(sample_configuration(rng, preset, (1, 2, 2)), preset=preset)
    beliefs = rng.dirichlet(np.ones(game.n_hypotheses), size=4)
    V = plan_values(game, beliefs)
    for belief, values in zip(beliefs, V, strict=True):
        Q = backward_induction(game, belief_expected_reward(game, belief), gamma=game.gamma)
        np.testing.assert_allclose(belief @ values[: game.horizon], Q.max(axis=(2, 3)), atol=1e-9)
    np.testing.assert_allclose(V[0], naive_plan_values(game, beliefs[0]), atol=1e-9)


# -- a single hypothesis: the full-information planner -------------------------------------------


def single_hypothesis(game: ICPLGame, theta: int) -> ICPLGame:
    return dataclasses.replace(
        game,
        R_human=game.R_human[theta : theta + 1],
        hypothesis_names=game.hypothesis_names[theta : theta + 1],
    )


def full_information_scores(game: ICPLGame, t: int, s: int, lookahead: int, rounds_after: int) -> np.ndarray:
    """The known-θ planner: best responses to π̂_h(·|s; θ) for ``lookahead`` steps, then Eq. 5 with θ."""
    (theta_reward,) = game.expected_composite_reward
    Q = backward_induction(game, theta_reward, gamma=game.gamma)
    V = np.vstack([Q.max(axis=(2, 3)), np.zeros(game.n_states)])
    after = rounds_after * V[0, game.initial_state]

    def value(t_: int, s_: int, k: int) -> float:
        if game.terminal[s_] or t_ == game.horizon:
            return 0.0
        if k == lookahead:
            return float(V[t_, s_])
        return float(max(score(t_, s_, k)[np.isfinite(score(t_, s_, k))]))

    def score(t_: int, s_: int, k: int) -> np.ndarray:
        pi = human_model(game, potentials(game, 0.9), 1.0, 0, s_)
        out = np.full(game.n_robot_actions, -np.inf)
        for a_r in np.flatnonzero(game.available_robot[s_]):
            out[a_r] = sum(
                pi[a_h]
                * game.T[s_, a_r, a_h, s2]
                * (theta_reward[s_, a_r, a_h] + game.gamma * value(t_ + 1, s2, k + 1))
                for a_h in np.flatnonzero(game.available_human[s_])
                for s2 in range(game.n_states)
                if game.T[s_, a_r, a_h, s2] > 0
            )
        return out

    return score(t, s, 0) + after


@pytest.mark.parametrize("lookahead", [1, 2, 3])
def test_with_a_single_hypothesis_it_is_the_full_information_planner_and_learns_nothing(lookahead):
    rng = np.random.default_rng(11)
    preset = PRESETS["paper"]
    for _ in range(4):
        config = sample_configuration(rng, preset, (1, 1, 2))
        game = single_hypothesis(declutter_game(config, preset=preset), config.true_hypothesis)
        robot = bapl(game, lookahead=lookahead, rounds=4)
        state = robot.start_round(robot.initial_state())
        for s in np.flatnonzero(~game.terminal)[:5]:
            decision = robot.decide(state, int(s))
            expected = full_information_scores(game, 0, int(s), lookahead, rounds_after=3)
            np.testing.assert_allclose(decision.scores, expected, atol=TOLERANCE)
            finite = np.isfinite(decision.scores)
            np.testing.assert_allclose(decision.learning_value[finite], 0.0, atol=TOLERANCE)


def test_with_a_single_hypothesis_and_one_step_it_plays_as_bal_with_the_truth():
    """Lookahead 1 with Θ^h = {θ^h}: Eq. 4 with the true reward, the paper's full-information planner."""
    rng = np.random.default_rng(5)
    preset = PRESETS["paper"]
    for i in range(6):
        config = sample_configuration(rng, preset, (1, 2, 2))
        game = single_hypothesis(declutter_game(config, preset=preset), config.true_hypothesis)
        human = optimistic_human(game, 0, beta=1.0)
        planner = interact(
            game, 0, bapl(game, lookahead=1, rounds=3, seed=i), human, rounds=3, rng=np.random.default_rng(i)
        )
        known = interact(game, 0, bal(game, seed=i), human, rounds=3, rng=np.random.default_rng(i))
        for a, b in zip(planner.rounds, known.rounds, strict=True):
            assert [r.step for r in a.steps] == [r.step for r in b.steps]
            for x, y in zip(a.steps, b.steps, strict=True):
                finite = np.isfinite(y.decision.scores)
                shift = x.decision.scores[finite] - y.decision.scores[finite]
                np.testing.assert_allclose(shift, shift[0], atol=TOLERANCE)  # the rounds after: a constant


# -- one step: the one-step look-ahead rule ---------------------------------------------------


def one_step_lookahead(
    game: ICPLGame, t: int, s: int, log_belief: np.ndarray, rounds_after: int
) -> np.ndarray:
    """The myopic value-of-information rule (knowledge gradient): act, see the human's action, then
    commit to Eq. 5's plan under the updated belief for this round and the rounds after.

    ``score(a_r) = Σ_θ b(θ) Σ_{a_h} π̂_h(a_h|s;θ) [R_θ + Σ_s' T (γ V_θ(t+1, s'; b') + m V_θ(0, s_0; b'))]``
    with ``b' = b'(b, s, a_h)`` of Algorithm 1.
    """
    potential = potentials(game, 0.9)
    belief = np.exp(log_belief)
    plans = {
        a_h: naive_plan_values(game, np.exp(update_log_belief(log_belief, potential[:, s, a_h], 1.0)))
        for a_h in np.flatnonzero(game.available_human[s])
    }
    out = np.full(game.n_robot_actions, -np.inf)
    for a_r in np.flatnonzero(game.available_robot[s]):
        total = 0.0
        for a_h, V in plans.items():
            for q in range(game.n_hypotheses):
                w = belief[q] * human_model(game, potential, 1.0, q, s)[a_h]
                future = sum(
                    game.T[s, a_r, a_h, s2] * (0.0 if game.terminal[s2] else V[t + 1, q, s2])
                    for s2 in range(game.n_states)
                )
                total += w * (
                    game.expected_composite_reward[q, s, a_r, a_h]
                    + game.gamma * future
                    + rounds_after * V[0, q, game.initial_state]
                )
        out[a_r] = total
    return out


def test_with_the_horizon_cut_to_one_step_it_is_the_one_step_lookahead_rule():
    rng = np.random.default_rng(8)
    preset = PRESETS["paper"]
    for _ in range(3):
        game = declutter_game(
            sample_configuration(rng, preset, (1, 1, 1)), preset=dataclasses.replace(preset, horizon=8)
        )
        log_belief = random_belief(rng, game.n_hypotheses)
        for s in np.flatnonzero(~game.terminal):
            values = bapl(game, lookahead=1).planner.root_values(2, int(s), log_belief, rounds_after=2)
            expected = one_step_lookahead(game, 2, int(s), log_belief, rounds_after=2)
            np.testing.assert_allclose(values.scores, expected, atol=TOLERANCE)


# -- learning is worth something when Algorithm 1 is Bayes' rule ----------------------------------


@settings(max_examples=40, deadline=None)
@given(tiny_games(ties=False), st.integers(1, 3), st.integers(0, 3), st.integers(0, 2**32 - 1))
def test_learning_is_never_worth_less_than_nothing_when_algorithm_1_is_bayes_rule(
    game, lookahead, after, seed
):
    """With continuous random rewards every hypothesis has one best action per state, so the
    update of Algorithm 1 is Bayes' rule for the optimistic human; a plan that adapts to what it
    observes is then worth at least as much as the same plan without learning, for every action."""
    potential = potentials(game, 0.9)
    best = (potential == 0.9) & game.available_human[None]
    assume(np.all(best.sum(axis=2)[:, ~game.terminal] == 1))
    rng = np.random.default_rng(seed)
    s = int(rng.choice(np.flatnonzero(~game.terminal)))
    values = bapl(game, lookahead=lookahead).planner.root_values(
        0, s, random_belief(rng, game.n_hypotheses), rounds_after=after
    )
    finite = np.isfinite(values.scores)
    assert np.all(values.learning[finite] >= -1e-9)


# -- the robot ----------------------------------------------------------------------------------


def test_bapl_is_in_the_registry_and_gets_the_interactions_length():
    game = dishwasher_game()
    assert "bapl" in ROBOTS
    robot = make_robot("bapl", game, seed=3, interaction_rounds=6)
    assert robot.name == "BaPL" and robot.rounds == 6  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="interaction's length"):
        make_robot("bapl", game, rounds=3)
    assert make_robot("bal", game, interaction_rounds=6).name == "BaL"  # robots without rounds ignore it


@pytest.mark.parametrize(
    "parameters, message",
    [
        ({"lookahead": 0}, "lookahead"),
        ({"lookahead": True}, "lookahead"),
        ({"lookahead": 1.5}, "lookahead"),
        ({"rounds": 0}, "rounds"),
        ({"lam": 0.5}, "lambda"),
        ({"beta": float("inf")}, "beta"),
        ({"seed": -1}, "seed"),
        ({"learning_starts_round": -1}, "learning_starts_round"),
        ({"plan_learning": 1}, "plan_learning"),
    ],
)
def test_bad_parameters_are_rejected(parameters, message):
    with pytest.raises(ValueError, match=message):
        bapl(dishwasher_game(), **parameters)


def test_the_factorys_defaults_are_the_documented_ones():
    robot = bapl(dishwasher_game())
    assert (robot.name, robot.lam, robot.beta, robot.lookahead, robot.rounds) == (
        "BaPL",
        0.9,
        1.0,
        DEFAULT_LOOKAHEAD,
        None,
    )
    assert (robot.learning_starts_round, robot.plan_learning, robot.seed) == (0, True, 0)


def test_the_planner_rejects_what_it_cannot_use_and_learns_by_default():
    game = dishwasher_game()
    with pytest.raises(ValueError, match="beta must be positive and finite, got inf"):
        BeliefSpacePlanner(game, 0.9, float("inf"), 2)
    planner = BeliefSpacePlanner(game, 0.9, 5.0, 2)
    s, uniform = game.initial_state, np.log([0.5, 0.5])
    message = f"step {game.horizon} is outside the round's horizon of {game.horizon} steps"
    with pytest.raises(ValueError, match=message):
        planner.root_values(game.horizon, s, uniform, rounds_after=0)
    with pytest.raises(ValueError, match="rounds_after must be non-negative, got -1"):
        planner.root_values(0, s, uniform, rounds_after=-1)
    with pytest.raises(ValueError, match=r"log_belief must have shape \(2,\), got \(3,\)"):
        planner.root_values(0, s, np.log(np.full(3, 1 / 3)), rounds_after=0)
    default = planner.root_values(0, s, uniform, rounds_after=1).scores
    np.testing.assert_array_equal(
        default, planner.root_values(0, s, uniform, rounds_after=1, learn=True).scores
    )
    assert not np.array_equal(default, planner.root_values(0, s, uniform, rounds_after=1, learn=False).scores)


def test_bad_calls_are_rejected():
    game = dishwasher_game()
    robot = bapl(game)
    with pytest.raises(ValueError, match="start_round"):
        robot.decide(robot.initial_state(), game.initial_state)
    state = robot.start_round(robot.initial_state())
    with pytest.raises(ValueError, match="not a state"):
        robot.decide(state, game.n_states)
    with pytest.raises(ValueError, match="terminal"):
        robot.decide(state, int(np.flatnonzero(game.terminal)[0]))
    with pytest.raises(
        ValueError, match=f"step {game.horizon} is past the round's horizon of {game.horizon}"
    ):
        robot.decide(BeliefState(state.log_belief, RoundClock(0, game.horizon)), game.initial_state)


def test_a_decision_depends_only_on_the_seed_and_the_replayed_steps():
    preset = PRESETS["authors-code"]
    config = sample_configuration(np.random.default_rng(4), preset, (1, 2, 2))
    game = declutter_game(config, preset=preset)
    human = optimistic_human(game, config.true_hypothesis, beta=1.0)

    def play(robot):
        return interact(game, config.true_hypothesis, robot, human, rounds=3, rng=np.random.default_rng(9))

    first = play(bapl(game, beta=5.0, rounds=3, learning_starts_round=1, seed=7))
    second = play(bapl(game, beta=5.0, rounds=3, learning_starts_round=1, seed=7))
    fresh = bapl(game, beta=5.0, rounds=3, learning_starts_round=1, seed=7)
    state = fresh.initial_state()
    for played, again in zip(first.rounds, second.rounds, strict=True):
        state = fresh.start_round(state)
        for x, y in zip(played.steps, again.steps, strict=True):
            assert x.step == y.step
            replayed = fresh.decide(state, x.step.state)  # a server rebuilds the state like this
            assert replayed.action == x.decision.action
            np.testing.assert_array_equal(replayed.scores, x.decision.scores)
            np.testing.assert_array_equal(replayed.learning_value, x.decision.learning_value)
            state = fresh.observe(state, x.step)


def test_a_round_that_does_not_learn_plans_without_learning_and_keeps_its_belief():
    """The authors' first round updates nothing, so there is nothing to learn in it: learning value 0."""
    game = figure_11_game()
    robot = bapl(game, rounds=3, learning_starts_round=1)
    state = robot.start_round(robot.initial_state())
    decision = robot.decide(state, game.initial_state)
    finite = np.isfinite(decision.scores)
    np.testing.assert_allclose(decision.learning_value[finite], 0.0, atol=TOLERANCE)
    step = Step(
        game.initial_state, decision.action, 1, int(np.argmax(game.T[game.initial_state, decision.action, 1]))
    )
    np.testing.assert_array_equal(robot.observe(state, step).log_belief, state.log_belief)


def test_the_rounds_after_are_what_learning_in_this_round_is_worth():
    """The dishwasher with rounds to come: the human's first choice is worth more the more rounds follow."""
    game = dishwasher_game()
    gains = []
    for rounds in (1, 2, 6):
        robot = bapl(game, rounds=rounds)
        decision = robot.decide(robot.start_round(robot.initial_state()), game.initial_state)
        gains.append(decision.learning_value[2])  # waiting
    assert gains[0] < gains[1] < gains[2]


def test_in_the_last_round_nothing_follows_and_an_unknown_length_values_only_this_round():
    game = dishwasher_game()
    belief = np.log([0.7, 0.3])
    last = bapl(game, rounds=3).decide(BeliefState(belief, RoundClock(2, 0)), game.initial_state)
    for robot in (bapl(game), bapl(game, rounds=1)):
        alone = robot.decide(BeliefState(belief, RoundClock(0, 0)), game.initial_state)
        np.testing.assert_array_equal(alone.scores, last.scores)
    first = bapl(game, rounds=3).decide(BeliefState(belief, RoundClock(0, 0)), game.initial_state)
    assert first.learning_value[2] > last.learning_value[2]  # two rounds to come make waiting worth more


def test_learning_starts_in_the_round_learning_starts_round_names():
    game = dishwasher_game()
    robot = bapl(game, beta=2.0, learning_starts_round=1)
    s, a_h = game.initial_state, 1
    step = Step(s, 0, a_h, int(np.argmax(game.T[s, 0, a_h])))
    for round_index, expected in ((0, [0.5, 0.5]), (1, naive.observe(game, 0.9, 2.0, [0.5, 0.5], s, a_h))):
        state = BeliefState(np.log([0.5, 0.5]), RoundClock(round_index, 0))
        assert np.allclose(robot.observe(state, step).belief, expected, atol=1e-12)


def test_a_decision_carries_its_belief_and_algorithm_1s_predicted_human():
    game = dishwasher_game()
    robot = bapl(game, beta=2.0, rounds=2)
    state = BeliefState(np.log([0.8, 0.2]), RoundClock(0, 0))
    s = game.initial_state
    decision = robot.decide(state, s)
    np.testing.assert_array_equal(decision.belief, state.belief)
    expected = naive.mixture(game, 0.9, 2.0, [0.8, 0.2], s)  # line 9: Σ_θ b(θ) π̂_h(a_h | s; θ)
    for a_h in range(game.n_human_actions):
        assert decision.predicted_human[a_h] == pytest.approx(expected.get(a_h, 0.0), abs=1e-12)


def test_the_ablation_without_planned_learning_scores_the_frozen_values():
    game = figure_11_game()
    learner, frozen = bapl(game, rounds=3, beta=5.0), bapl(game, rounds=3, beta=5.0, plan_learning=False)
    state = learner.start_round(learner.initial_state())
    with_learning, without = (
        learner.decide(state, game.initial_state),
        frozen.decide(state, game.initial_state),
    )
    finite = np.isfinite(with_learning.scores)
    frozen_values = with_learning.scores[finite] - with_learning.learning_value[finite]
    np.testing.assert_allclose(without.scores[finite], frozen_values, atol=TOLERANCE)
    np.testing.assert_allclose(without.learning_value[finite], 0.0, atol=TOLERANCE)
    assert with_learning.learning_value[finite].max() > 1.0  # at robot β 5 learning is worth something here


def test_eq_4_read_literally_in_a_search_makes_learning_look_harmful():
    """The reading the search does not use, and why (``docs/science.md``, "BaPL").

    Eq. 4 weights ``Q(s, a_r, a_h, b)`` by the mixture ``π̂_h(a_h | s)``, as if the human's action
    and its reward were independent. One step of that in belief space: the human who takes the cup
    does so because it likes cups, yet its cup is counted at the prior's average (7) and the bowls
    left are then valued under the posterior, which says bowls are worth little to it. Every action
    of the dishwasher's first decision then has a negative "value of learning"; keeping θ inside
    the expectation, as the search does, gives 0 or more.
    """
    game = dishwasher_game()
    s, log_belief = game.initial_state, np.log([0.5, 0.5])
    potential = potentials(game, 0.9)
    belief = np.exp(log_belief)
    mixture = belief @ np.array([human_model(game, potential, 1.0, q, s) for q in range(2)])

    def next_value(b):
        Q = backward_induction(
            game,
            game.expected_known_reward + np.tensordot(b, game.expected_human_reward, 1),
            gamma=game.gamma,
        )
        return Q[1].max(axis=(1, 2))

    frozen_V = next_value(belief)
    literal = []
    for a_r in np.flatnonzero(game.available_robot[s]):
        change = 0.0
        for a_h in np.flatnonzero(game.available_human[s]):
            updated = np.exp(update_log_belief(log_belief, potential[:, s, a_h], 1.0))
            s2 = int(np.argmax(game.T[s, a_r, a_h]))
            change += mixture[a_h] * game.gamma * (next_value(updated)[s2] - frozen_V[s2])
        literal.append(change)
    assert max(literal) < -0.4
    values = bapl(game, lookahead=1).planner.root_values(0, s, log_belief, rounds_after=0)
    assert np.all(values.learning[np.isfinite(values.scores)] >= -1e-9)


def test_a_beliefs_plan_is_the_same_bits_alone_in_a_batch_or_from_the_cache():
    """So a server worker with a warm cache stores what a fresh replay computes (one BLAS thread)."""
    from study.belief_planning import plan_values

    preset = PRESETS["paper"]
    game = declutter_game(sample_configuration(np.random.default_rng(0), preset, (1, 2, 2)), preset=preset)
    beliefs = np.random.default_rng(5).dirichlet(np.ones(game.n_hypotheses), size=12)
    alone = [plan_values(game, beliefs[i : i + 1])[0] for i in range(len(beliefs))]
    for n in (2, 5, 12):
        for i, values in enumerate(plan_values(game, beliefs[:n])):
            assert np.array_equal(values, alone[i])
    warm = bapl(game, rounds=3)
    state = warm.start_round(warm.initial_state())
    for s in np.flatnonzero(~game.terminal)[:6]:
        warm.decide(state, int(s))  # fills the cache with other beliefs
    for s in np.flatnonzero(~game.terminal)[:6]:
        cold = bapl(game, rounds=3)
        assert np.array_equal(warm.decide(state, int(s)).scores, cold.decide(state, int(s)).scores)


def test_one_robot_decides_the_same_from_many_threads_while_its_cache_evicts(monkeypatch):
    """The server may ask one cached robot from two request threads at once."""
    from concurrent.futures import ThreadPoolExecutor

    import study.belief_planning

    monkeypatch.setattr(study.belief_planning, "LEAF_CACHE_SIZE", 8)
    preset = PRESETS["paper"]
    game = declutter_game(sample_configuration(np.random.default_rng(2), preset, (1, 2, 2)), preset=preset)
    shared = bapl(game, rounds=3)
    state = shared.start_round(shared.initial_state())
    rng = np.random.default_rng(0)
    calls = [
        (int(s), random_belief(rng, game.n_hypotheses))
        for s in np.flatnonzero(~game.terminal)
        for _ in range(2)
    ]

    def decide(call):
        s, log_belief = call
        return shared.decide(BeliefState(log_belief, state.clock), s).scores

    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(decide, calls))
    for (s, log_belief), scores in zip(calls, threaded, strict=True):
        fresh = bapl(game, rounds=3)
        assert np.array_equal(scores, fresh.decide(BeliefState(log_belief, state.clock), s).scores)
    assert len(shared.planner._leaves) <= 8


# -- the search's size, its tie rule and its cache -----------------------------------------------


def naive_inner_nodes(
    game: ICPLGame,
    t: int,
    s: int,
    log_belief: np.ndarray,
    *,
    lam: float,
    beta: float,
    lookahead: int,
    learn: bool,
) -> int:
    """Distinct inner nodes ``(level, s, b)`` of the walk: not terminal, before the step limit and
    above the lookahead, reached by available joint actions with ``T > 0``; beliefs equal to 9
    decimals are one node (the search meets equal beliefs exactly, whatever path reached them)."""
    potential = potentials(game, lam)
    seen: set[tuple] = set()

    def walk(t_: int, s_: int, lb: np.ndarray, k: int) -> None:
        if game.terminal[s_] or t_ == game.horizon or k == lookahead:
            return
        key = (k, s_, tuple(np.round(lb, 9) + 0.0))
        if key in seen:
            return
        seen.add(key)
        for a_r in range(game.n_robot_actions):
            for a_h in range(game.n_human_actions):
                if not (game.available_robot[s_, a_r] and game.available_human[s_, a_h]):
                    continue
                child_lb = update_log_belief(lb, potential[:, s_, a_h], beta) if learn else lb
                for s2 in range(game.n_states):
                    if game.T[s_, a_r, a_h, s2] > 0:
                        walk(t_ + 1, s2, child_lb, k + 1)

    walk(t, s, np.asarray(log_belief, dtype=float), 0)
    return len(seen)


@settings(max_examples=40, deadline=None)
@given(tiny_games(), st.integers(1, 3), st.booleans(), st.integers(0, 2**32 - 1))
def test_the_search_counts_each_distinct_inner_node_once(game, lookahead, learn, seed):
    rng = np.random.default_rng(seed)
    log_belief = random_belief(rng, game.n_hypotheses)
    s = int(rng.choice(np.flatnonzero(~game.terminal)))
    t = int(rng.integers(game.horizon))
    planner = BeliefSpacePlanner(game, 0.9, 5.0, lookahead)
    values = planner.root_values(t, s, log_belief, rounds_after=1, learn=learn)
    kwargs = {"lam": 0.9, "beta": 5.0, "lookahead": lookahead, "learn": learn}
    assert values.nodes == naive_inner_nodes(game, t, s, log_belief, **kwargs)


@pytest.mark.parametrize("lookahead", [1, 2, 3])
def test_the_search_counts_each_distinct_inner_node_once_in_deterministic_games(lookahead):
    """Decluttering's transitions are deterministic (most ``T`` are 0) and its beliefs meet again."""
    preset = PRESETS["paper"]
    games = [
        dishwasher_game(),
        figure_11_game(),
        declutter_game(sample_configuration(np.random.default_rng(1), preset, (1, 2, 2)), preset=preset),
    ]
    for game in games:
        uniform = np.log(np.full(game.n_hypotheses, 1 / game.n_hypotheses))
        planner = BeliefSpacePlanner(game, 0.9, 1.0, lookahead)
        for learn in (True, False):
            values = planner.root_values(0, game.initial_state, uniform, rounds_after=2, learn=learn)
            kwargs = {"lam": 0.9, "beta": 1.0, "lookahead": lookahead, "learn": learn}
            assert values.nodes == naive_inner_nodes(game, 0, game.initial_state, uniform, **kwargs)


def tie_edge_game(horizon: int) -> ICPLGame:
    """A chain ``s0 → … → end``, one human action. In the last state before the end, under θ0 robot
    action 1 is worth exactly ``TIE_TOLERANCE`` less than action 0 (a step cost of -1 each); under θ1
    action 1 is worth 10 and action 0 nothing. Earlier states have one available robot action."""
    S = horizon + 1
    T = np.zeros((S, 2, 1, S))
    for s in range(S):
        T[s, :, :, min(s + 1, S - 1)] = 1.0
    R_human = np.zeros((2, *T.shape))
    last = S - 2
    R_human[0, last, :, 0, S - 1] = (-1.0, -1.0 - TIE_TOLERANCE)
    R_human[1, last, 1, 0, S - 1] = 10.0
    available_robot = np.ones((S, 2), dtype=bool)
    available_robot[:last, 1] = False
    return ICPLGame(
        name="tie edge",
        T=T,
        R_task=np.zeros_like(T),
        R_robot=np.zeros_like(T),
        R_human=R_human,
        available_robot=available_robot,
        available_human=np.ones((S, 1), dtype=bool),
        terminal=np.arange(S) == S - 1,
        initial_state=0,
        horizon=horizon,
        robot_actions=("r0", "r1"),
        human_actions=("h0",),
        state_names=tuple(f"s{i}" for i in range(S)),
        hypothesis_names=("θ0", "θ1"),
        gamma=1.0,
    )


def test_eq_5s_plan_counts_a_joint_action_at_the_tolerance_edge_as_tied():
    """As for every rational agent (``study.choice``, the edge included): with the belief on θ0 the
    two joint actions tie, so the plan's value under each θ is their mean."""
    from study.belief_planning import plan_values

    game = tie_edge_game(horizon=1)
    belief = np.array([1.0, 0.0])
    (V,) = plan_values(game, belief[None])
    assert V[0, :, 0].tolist() == pytest.approx([-1.0 - TIE_TOLERANCE / 2, 5.0], abs=1e-12)
    np.testing.assert_allclose(V, naive_plan_values(game, belief), atol=1e-12)


def test_the_robots_choice_below_the_root_counts_an_action_at_the_tolerance_edge_as_tied():
    """One level below the root the robot's two actions score exactly ``TIE_TOLERANCE`` apart under
    the belief on θ0: the node's value is their mean, ``TIE_TOLERANCE / 2`` below the better one."""
    game = tie_edge_game(horizon=2)
    log_belief = np.array([0.0, -np.inf])  # the belief (1, 0)
    values = BeliefSpacePlanner(game, 0.9, 1.0, 2).root_values(0, 0, log_belief, rounds_after=0)
    expected = naive_scores(game, 0, 0, log_belief, lam=0.9, beta=1.0, lookahead=2, rounds_after=0)
    assert values.scores[0] == pytest.approx(-1.0 - TIE_TOLERANCE / 2, abs=1e-13)
    np.testing.assert_allclose(values.scores, expected, atol=1e-13)


def test_the_plan_cache_keeps_its_size_and_drops_the_oldest_first(monkeypatch):
    import study.belief_planning

    monkeypatch.setattr(study.belief_planning, "LEAF_CACHE_SIZE", 4)
    game = dishwasher_game()
    planner = BeliefSpacePlanner(game, 0.9, 1.0, 2)
    beliefs = [np.log([p, 1 - p]) for p in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)]
    for belief in beliefs:
        planner._plan_values([belief[None]])
    kept = [np.round(belief, study.belief_planning.BELIEF_DECIMALS).tobytes() for belief in beliefs[-4:]]
    assert list(planner._leaves) == kept


def near_tie_game(gap: float) -> ICPLGame:
    """The human's first action moves the belief (two children of the root, two beliefs); then the
    robot's two actions differ by ``gap`` under every θ, so by ``gap`` under any belief."""
    T = np.zeros((3, 2, 2, 3))
    T[0, :, :, 1] = T[1, :, :, 2] = T[2, :, :, 2] = 1.0
    R_task = np.zeros_like(T)
    R_task[1, :, 0, 2] = (1.0, 1.0 - gap)
    R_human = np.zeros((2, *T.shape))
    R_human[0, 0, :, 0, 1] = R_human[1, 0, :, 1, 1] = 1.0  # θ0 prefers h0 in s0, θ1 h1
    available_robot = np.array([[True, False], [True, True], [True, True]])
    available_human = np.array([[True, True], [True, False], [True, True]])
    game = ICPLGame(
        name="near tie",
        T=T,
        R_task=R_task,
        R_robot=np.zeros_like(T),
        R_human=R_human,
        available_robot=available_robot,
        available_human=available_human,
        terminal=np.array([False, False, True]),
        initial_state=0,
        horizon=2,
        robot_actions=("r0", "r1"),
        human_actions=("h0", "h1"),
        state_names=("s0", "s1", "end"),
        hypothesis_names=("θ0", "θ1"),
        gamma=1.0,
    )
    return game


@pytest.mark.parametrize("gap", [0.5 * TIE_TOLERANCE, 1.5 * TIE_TOLERANCE])
def test_a_near_tie_below_the_root_is_judged_under_the_normalised_belief(gap):
    """Tied below ``TIE_TOLERANCE`` (the node's value is the mean of the two actions, ``gap / 2``
    below the exact tie's), not above it (the better action's, the exact tie's value)."""
    uniform = np.log([0.5, 0.5])

    def scores(game: ICPLGame) -> np.ndarray:
        return BeliefSpacePlanner(game, 0.9, 5.0, 2).root_values(0, 0, uniform, rounds_after=0).scores

    game = near_tie_game(gap)
    expected = naive_scores(game, 0, 0, uniform, lam=0.9, beta=5.0, lookahead=2, rounds_after=0)
    np.testing.assert_allclose(scores(game), expected, atol=1e-13)
    shift = gap / 2 if gap < TIE_TOLERANCE else 0.0
    assert scores(game)[0] == pytest.approx(scores(near_tie_game(0.0))[0] - shift, abs=1e-13)
