import dataclasses
import math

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
    sample_configuration,
)
from study.humans import optimistic_human
from study.interaction import interact
from study.planning import backward_induction, optimal_return
from study.robots.base import Decision, RoundClock, Step
from study.robots.bayesian import BayesianLearner, baisl, bal
from tests import naive
from tests.strategies import declutter_cases, games

CUP, BOWL, NOOP = 0, 1, 2
NOOP_LIGHT = 1  # the No-Op of a one-type game


def test_figure_6_bal_reaches_for_the_cup_and_baisl_lets_the_human_choose():
    game = dishwasher_game()
    s0 = game.initial_state
    bal_robot, baisl_robot = bal(game), baisl(game)
    bal_first = bal_robot.decide(bal_robot.start_round(bal_robot.initial_state()), s0)
    baisl_first = baisl_robot.decide(baisl_robot.start_round(baisl_robot.initial_state()), s0)
    assert bal_first.action == CUP
    assert baisl_first.action != CUP
    # Taking the cup leaves only bowls: nothing to learn. A bowl or waiting leaves the human the
    # informative choice between cup and bowl; waiting also keeps the robot off the cup.
    assert baisl_first.information_gain[CUP] == pytest.approx(0.0)
    assert baisl_first.information_gain[BOWL] > 0 and baisl_first.information_gain[NOOP] > 0
    assert baisl_first.alpha == 1.0
    assert baisl_first.action == NOOP

    human = optimistic_human(game, 0)
    bal_result = interact(game, 0, bal_robot, human, rounds=1, rng=np.random.default_rng(0))
    baisl_result = interact(game, 0, baisl_robot, human, rounds=1, rng=np.random.default_rng(0))
    # The human reveals its preference by taking the cup the robot left it ...
    assert baisl_result.rounds[0].steps[0].step.human_action == CUP
    assert baisl_result.rounds[0].steps[1].decision.belief[0] > 0.5
    # ... and the team gains exactly (10 + 4) - (7 + 4): the cup goes to the one who values it more.
    assert baisl_result.returns[0] - bal_result.returns[0] == pytest.approx(3.0)
    assert baisl_result.returns[0] == pytest.approx(optimal_return(game, 0))


@pytest.mark.parametrize(
    ("weight", "game_changes", "expected"),
    [
        # docs/science.md, "Figure 6": BaL reaches for the cup; BaISL (w = 10) waits.
        (0.0, {}, {"action": CUP, "scores": (31.614, 28.772, 31.564)}),
        (10.0, {}, {"action": NOOP, "scores": (31.614, 29.432, 32.225), "gain": (0.0, 0.066, 0.066)}),
        # With w = 1 on the normalised entropy BaISL still waits, by a hair.
        (1.0, {}, {"action": NOOP, "scores": (31.614, 28.838, 31.630)}),
        # The literal Eq. 8 (w = 1, entropy in nats, i.e. w = log 2 on the normalised entropy): the cup.
        (math.log(2), {}, {"action": CUP}),
        # At γ = 1 BaL's two best actions tie: the discount alone decides between the cup and waiting.
        (0.0, {"gamma": 1.0}, {"tied": (CUP, NOOP)}),
    ],
)
def test_figure_6_first_decisions_follow_the_naive_eqs_4_and_8(weight, game_changes, expected):
    game = dataclasses.replace(dishwasher_game(), **game_changes)
    robot = bal(game) if weight == 0 else baisl(game, info_gain_weight=weight)
    decision = robot.decide(robot.start_round(robot.initial_state()), game.initial_state)
    scores, reward_scores = naive.bayesian_scores(game, 0.9, 1.0, weight, [0.5, 0.5], 0, game.initial_state)
    assert np.allclose(decision.scores, scores, atol=1e-9)
    if "action" in expected:
        assert decision.action == expected["action"] and naive.tied_best(scores) == [expected["action"]]
    if "scores" in expected:
        assert tuple(round(v, 3) for v in decision.scores) == expected["scores"]
    if "gain" in expected:
        assert tuple(round(v, 3) for v in decision.information_gain) == expected["gain"]
        assert decision.alpha == 1.0 and np.allclose(decision.reward_scores, reward_scores, atol=1e-9)
    if "tied" in expected:
        assert naive.tied_best(scores) == list(expected["tied"])
        assert decision.action in expected["tied"]


def _naive_round_check(robot, game, rng, weight, n_rounds, learning_starts_round=0):
    """Play rounds against a random human; check every decision against the naive Eqs. 4/8 at its step."""
    state = robot.initial_state()
    belief = [1.0 / game.n_hypotheses] * game.n_hypotheses
    for r in range(n_rounds):
        state = robot.start_round(state)
        s = game.initial_state
        for t in range(game.horizon):
            if game.terminal[s]:
                break
            decision = robot.decide(state, s)
            scores, reward_scores = naive.bayesian_scores(game, robot.lam, robot.beta, weight, belief, t, s)
            assert np.allclose(decision.belief, belief, atol=1e-12)
            assert np.allclose(decision.scores, scores, atol=1e-9)
            assert decision.action in naive.tied_best(scores)
            if weight > 0:
                assert np.allclose(decision.reward_scores, reward_scores, atol=1e-9)
                assert decision.departs == (decision.action not in naive.tied_best(reward_scores))
            else:
                assert decision.reward_scores is None and decision.departs is None
            a_h = int(rng.choice(np.flatnonzero(game.available_human[s])))
            s2 = int(rng.choice(game.n_states, p=game.T[s, decision.action, a_h]))
            state = robot.observe(state, Step(s, decision.action, a_h, s2))
            if r >= learning_starts_round:
                belief = naive.observe(game, robot.lam, robot.beta, belief, s, a_h)
            s = s2


@given(
    games(horizon=3),
    st.integers(0, 2**31 - 1),
    st.sampled_from([0.0, 10.0]),
    st.sampled_from([1.0, 5.0]),
    st.integers(0, 1),
)
def test_every_decision_of_a_round_follows_the_naive_eqs_4_and_8_at_its_own_step(
    case, seed, weight, beta, learning_starts_round
):
    # A horizon of 3 steps with up to 6 objects: what remains to do depends on the step, so the
    # value function the robot reads must be the one of its own step (t steps taken, 3 - t left).
    game, _ = case
    make = bal if weight == 0 else lambda g, **kw: baisl(g, info_gain_weight=weight, **kw)
    robot = make(game, beta=beta, learning_starts_round=learning_starts_round, seed=seed)
    _naive_round_check(robot, game, np.random.default_rng(seed), weight, 2, learning_starts_round)


def test_the_value_read_at_each_step_is_the_one_with_the_steps_left():
    # Three light objects worth 3 to each agent and a round of two steps.
    light = ObjectType("light", heavy=False, fragile=False)
    config = DeclutterConfig((3.0,), (3.0,), (3,), ((3.0,),))
    game = declutter_game(config, preset=dataclasses.replace(PRESETS["paper"], horizon=2), types=(light,))
    robot = bal(game)
    state = robot.start_round(robot.initial_state())
    s = game.initial_state
    first = robot.decide(state, s)
    # Take a step in which nothing happens (both wait): the state is the same, one step is gone.
    state = robot.observe(state, Step(s, NOOP_LIGHT, NOOP_LIGHT, s))
    second = robot.decide(state, s)
    # Same state, one step fewer: with two steps left the team can still clear all three objects,
    # with one at most two, so the scores (take 12.94, wait 11.36 against 7.45, 2.45) differ.
    assert not np.allclose(first.scores, second.scores)
    assert np.allclose(first.scores, naive.bayesian_scores(game, 0.9, 1.0, 0.0, [1.0], 0, s)[0])
    assert np.allclose(second.scores, naive.bayesian_scores(game, 0.9, 1.0, 0.0, [1.0], 1, s)[0])


def _play_rounds(robot, game, rng, n_rounds=2):
    """Drive a robot with random human actions; return its final state and (step, decision) per round."""
    state = robot.initial_state()
    rounds = []
    for _ in range(n_rounds):
        state = robot.start_round(state)
        s, played = game.initial_state, []
        for _ in range(game.horizon):
            if game.terminal[s]:
                break
            decision = robot.decide(state, s)
            a_h = int(rng.choice(np.flatnonzero(game.available_human[s])))
            step = Step(s, decision.action, a_h, int(np.argmax(game.T[s, decision.action, a_h])))
            played.append((step, decision))
            state = robot.observe(state, step)
            s = step.next_state
        rounds.append(played)
    return state, rounds


@given(declutter_cases(), st.integers(0, 2**31 - 1), st.sampled_from([bal, baisl]))
def test_replaying_the_observed_steps_rebuilds_the_state_and_the_decisions(case, seed, make):
    game, *_ = case
    final, rounds = _play_rounds(make(game, seed=seed), game, np.random.default_rng(seed))
    again = make(game, seed=seed)
    state = again.initial_state()
    for played in rounds:
        state = again.start_round(state)
        for step, decision in played:
            replayed = again.decide(state, step.state)
            assert replayed.action == decision.action
            assert np.array_equal(replayed.scores, decision.scores)
            state = again.observe(state, step)
    assert np.array_equal(state.log_belief, final.log_belief)
    assert state.clock == final.clock


def test_decision_explains_itself():
    game = dishwasher_game()
    robot = baisl(game)
    decision = robot.decide(robot.start_round(robot.initial_state()), game.initial_state)
    assert isinstance(decision, Decision)
    assert decision.belief.sum() == pytest.approx(1.0)
    assert decision.predicted_human.sum() == pytest.approx(1.0)
    assert decision.scores.shape == (game.n_robot_actions,)
    assert decision.information_gain.shape == (game.n_robot_actions,)


def test_decide_needs_a_started_round_within_the_horizon():
    game = dishwasher_game()
    robot = bal(game)
    with pytest.raises(ValueError, match="start_round"):
        robot.decide(robot.initial_state(), game.initial_state)
    late = dataclasses.replace(robot.start_round(robot.initial_state()), clock=RoundClock(0, game.horizon))
    with pytest.raises(ValueError, match="past the round's horizon"):
        robot.decide(late, game.initial_state)
    with pytest.raises(ValueError, match="state 99"):
        robot.decide(robot.start_round(robot.initial_state()), 99)


def test_invalid_learner_parameters():
    game = dishwasher_game()
    with pytest.raises(ValueError, match="info_gain_weight"):
        baisl(game, info_gain_weight=0.0)
    with pytest.raises(ValueError, match="learning_starts_round"):
        bal(game, learning_starts_round=-1)


def test_no_learning_before_learning_starts_round():
    game = dishwasher_game()
    robot = bal(game, learning_starts_round=1)
    state = robot.start_round(robot.initial_state())
    state = robot.observe(state, Step(game.initial_state, NOOP, CUP, game.initial_state))
    assert np.allclose(state.belief, 0.5)
    state = robot.observe(robot.start_round(state), Step(game.initial_state, NOOP, CUP, game.initial_state))
    assert state.belief[0] > 0.5


def test_single_hypothesis_has_no_information_to_seek():
    config = sample_configuration(np.random.default_rng(3), PRESETS["paper"])
    config = dataclasses.replace(config, hypotheses=(config.human_values,))
    game = declutter_game(config, preset=PRESETS["paper"])
    seeker, learner = baisl(game), bal(game)
    state = seeker.start_round(seeker.initial_state())
    decision = seeker.decide(state, game.initial_state)
    assert np.all(decision.information_gain == 0.0)
    assert np.array_equal(decision.scores, learner.decide(state, game.initial_state).scores)


class _JointPlanAgent:
    """A test double that plays its half of one fixed optimal joint plan under the true θ."""

    def __init__(self, game, theta, side):
        self.game, self.side, self.name = game, side, f"plan-{side}"
        self.Q = backward_induction(game, game.expected_composite_reward[theta], gamma=1.0)

    def initial_state(self):
        return RoundClock()

    def start_round(self, state):
        return state.next_round()

    def observe(self, state, step):
        return state.next_step()

    def _joint(self, state, s):
        return np.unravel_index(int(np.argmax(self.Q[state.step_index, s])), self.Q.shape[2:])

    def decide(self, state, s):
        a_r, _ = self._joint(state, s)
        return Decision(action=int(a_r), scores=self.Q[state.step_index, s].max(axis=1))

    def policy(self, state, s):
        p = np.zeros(self.game.n_human_actions)
        p[self._joint(state, s)[1]] = 1.0
        return p


@given(declutter_cases())
def test_a_team_that_knows_theta_reaches_the_optimum(case):
    game, config, *_ = case
    theta = config.true_hypothesis
    if game.terminal[game.initial_state]:
        return
    result = interact(
        game,
        theta,
        _JointPlanAgent(game, theta, "robot"),
        _JointPlanAgent(game, theta, "human"),
        rounds=2,
        rng=np.random.default_rng(0),
    )
    assert np.allclose(result.returns, result.optimum)


@pytest.mark.slow
@pytest.mark.parametrize("preset_name", ["paper", "authors-code"])
@pytest.mark.parametrize("make", [bal, baisl], ids=["BaL", "BaISL"])
def test_learners_reach_95_percent_of_optimal_by_round_6_with_a_rational_optimistic_human(preset_name, make):
    preset = PRESETS[preset_name]
    final_round = []
    for i in range(20):
        config = sample_configuration(np.random.default_rng(i), preset)
        game = declutter_game(config, preset=preset)
        theta = config.true_hypothesis
        kwargs = {"beta": preset.robot_beta, "learning_starts_round": preset.learning_starts_round, "seed": i}
        if make is baisl:
            kwargs["info_gain_weight"] = preset.info_gain_weight
        robot = make(game, **kwargs)
        human = optimistic_human(game, theta, may_noop=preset.humans_may_noop)
        result = interact(game, theta, robot, human, rounds=6, rng=np.random.default_rng(10_000 + i))
        final_round.append(result.fractions[-1])
    assert np.mean(final_round) >= 0.95


def test_the_factories_defaults_and_labels_are_the_documented_ones():
    game = dishwasher_game()
    learner, seeker = bal(game), baisl(game)
    assert (learner.name, learner.lam, learner.beta, learner.info_gain_weight, learner.seed) == (
        "BaL",
        0.9,
        1.0,
        0.0,
        0,
    )
    assert (seeker.name, seeker.lam, seeker.beta, seeker.info_gain_weight, seeker.seed) == (
        "BaISL",
        0.9,
        1.0,
        10.0,
        0,
    )
    assert learner.learning_starts_round == seeker.learning_starts_round == 0
    decision = learner.decide(learner.start_round(learner.initial_state()), game.initial_state)
    assert decision.information_gain is None and decision.alpha is None and decision.reward_scores is None


@pytest.mark.parametrize("make", [bal, baisl])
def test_ties_are_broken_by_the_seed_and_the_clock(make):
    # Two light objects worth the same to everyone and a single hypothesis: taking either is tied.
    light = ObjectType("light", heavy=False, fragile=False)
    config = DeclutterConfig((5.0, 5.0), (5.0, 5.0), (1, 1), ((5.0, 5.0),))
    game = declutter_game(config, preset=PRESETS["paper"], types=(light, light))
    state = make(game).start_round(make(game).initial_state())
    s = game.initial_state
    actions = [make(game, seed=k).decide(state, s).action for k in range(30)]
    assert set(actions) == {0, 1}
    assert actions == [make(game, seed=k).decide(state, s).action for k in range(30)]
    later = dataclasses.replace(state, clock=RoundClock(1, 0))
    assert [make(game, seed=k).decide(later, s).action for k in range(30)] != actions


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"info_gain_weight": -1.0}, "info_gain_weight must be finite and non-negative, got -1.0"),
        ({"info_gain_weight": float("inf")}, "info_gain_weight must be finite and non-negative, got inf"),
        ({"seed": -3}, "seed must be non-negative, got -3"),
        ({"learning_starts_round": -1}, "learning_starts_round must be non-negative, got -1"),
    ],
)
def test_the_learner_rejects_bad_parameters_with_what_was_wrong(parameters, message):
    with pytest.raises(ValueError, match=message):
        BayesianLearner(dishwasher_game(), **parameters)
