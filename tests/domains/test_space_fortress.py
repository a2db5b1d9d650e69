import dataclasses
import itertools
from collections import deque

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.domains.space_fortress import (
    FIGURE_11_CONFIG,
    HUMAN,
    ROBOT,
    START,
    SpaceFortressConfig,
    available_actions,
    figure_11_game,
    mirror,
    reachable_histories,
    sample_configuration,
    space_fortress_game,
    step_outcome,
)
from study.humans import expected_reward_human, optimistic_human
from study.interaction import interact
from study.planning import backward_induction, optimal_return
from study.robots.bayesian import baisl, bal
from tests import naive

# The rules of section 10 written again, independently of the module: who has done what is a
# pair of sets, the robot's first. Value vectors follow (act as bait, position to bait,
# position to shoot, shoot).
AB, PB, WAIT, PS, SH = range(5)
VALUE_SLOT = {AB: 0, PB: 1, PS: 2, SH: 3}
CAP = 3


def legal(done, agent, action):
    if action == WAIT:
        return True
    mine, everyone = done[agent], done[0] | done[1]
    if action in everyone or len(mine) >= CAP:
        return False
    if action == AB:
        return PB in mine
    if action == SH:
        return PS in mine and AB in everyone
    return True


def joint_step(done, a_r, a_h):
    """Next sets and what each agent completed; the robot wins an action both choose."""
    robot_did = a_r if a_r != WAIT and legal(done, 0, a_r) else None
    human_did = a_h if a_h != WAIT and legal(done, 1, a_h) and a_h != robot_did else None
    after = (
        done[0] | ({robot_did} if robot_did is not None else set()),
        done[1] | ({human_did} if human_did is not None else set()),
    )
    return (frozenset(after[0]), frozenset(after[1])), robot_did, human_did


def finished(done):
    return SH in done[0] | done[1]


def step_reward(done, a_r, a_h, robot_values, human_values, step_cost=-2.0):
    after, robot_did, human_did = joint_step(done, a_r, a_h)
    reward = 0.0 if finished(after) else step_cost
    reward += robot_values[VALUE_SLOT[robot_did]] if robot_did is not None else 0.0
    reward += human_values[VALUE_SLOT[human_did]] if human_did is not None else 0.0
    return after, reward


def legal_joint(done):
    return [
        (a_r, a_h)
        for a_r, a_h in itertools.product(range(5), repeat=2)
        if legal(done, 0, a_r) and legal(done, 1, a_h)
    ]


EMPTY = (frozenset(), frozenset())

values = st.tuples(*(st.integers(-5, 10).map(float) for _ in range(4)))


@st.composite
def configs(draw):
    human = draw(values)
    hypotheses = tuple(dict.fromkeys((human, tuple(reversed(human)))))
    if draw(st.booleans()):
        hypotheses = tuple(reversed(hypotheses))
    return SpaceFortressConfig(human_values=human, robot_values=draw(values), hypotheses=hypotheses)


# -- the rules in the arrays ---------------------------------------------------------------------


@given(configs())
def test_arrays_follow_the_rules_in_every_reachable_state(config):
    game = space_fortress_game(config)
    theta = config.true_hypothesis
    reward = game.composite_reward(theta)
    state_of = {EMPTY: game.initial_state}
    frontier = deque([EMPTY])
    while frontier:
        done = frontier.popleft()
        s = state_of[done]
        assert game.terminal[s] == finished(done)
        for agent, mask in ((0, game.available_robot[s]), (1, game.available_human[s])):
            assert mask.tolist() == [legal(done, agent, a) for a in range(5)], (done, agent)
        if finished(done):
            continue
        for a_r, a_h in legal_joint(done):
            after, expected = step_reward(done, a_r, a_h, config.robot_values, config.human_values)
            row = game.T[s, a_r, a_h]
            s_next = int(np.argmax(row))
            assert row[s_next] == 1.0
            assert reward[s, a_r, a_h, s_next] == pytest.approx(expected)
            if after in state_of:
                assert state_of[after] == s_next, (done, a_r, a_h)
            else:
                assert s_next not in state_of.values(), "two histories share one state"
                state_of[after] = s_next
                frontier.append(after)
    assert len(state_of) == game.n_states, "every state is reachable"


def test_states_are_numbered_in_the_order_a_breadth_first_search_meets_them():
    # Legal joint actions in index order, from the start. A stored step names its states by these
    # numbers (state_before, state_after), so the numbering is part of the stored data.
    game = figure_11_game()
    state_of = {EMPTY: game.initial_state}
    frontier = deque([EMPTY])
    while frontier:
        done = frontier.popleft()
        if finished(done):
            continue
        for a_r, a_h in legal_joint(done):
            after, _, _ = joint_step(done, a_r, a_h)
            if after not in state_of:
                state_of[after] = int(np.argmax(game.T[state_of[done], a_r, a_h]))
                frontier.append(after)
    assert list(state_of.values()) == list(range(game.n_states))


@given(configs())
def test_transitions_are_distributions_and_terminal_states_absorb(config):
    game = space_fortress_game(config)
    assert np.allclose(game.T.sum(axis=-1), 1.0)
    ends = np.flatnonzero(game.terminal)
    assert ends.size > 0
    for s in ends:
        assert np.all(game.T[s, :, :, s] == 1.0)
        assert game.available_robot[s].tolist() == [a == WAIT for a in range(5)]
        assert np.all(game.composite_reward(0)[s] == 0.0)


def test_both_choosing_to_position_for_bait_gives_it_to_the_robot():
    _, robot_did, human_did = step_outcome(START, PB, PB)
    assert (robot_did, human_did) == (PB, None)
    game = figure_11_game()
    s0 = game.initial_state
    s1 = int(np.argmax(game.T[s0, PB, PB]))
    assert game.R_robot[s0, PB, PB, s1] == 6.0
    assert game.R_human[0, s0, PB, PB, s1] == 0.0
    assert not game.available_human[s1, AB] and game.available_robot[s1, AB]


def test_a_bait_completed_in_a_step_does_not_enable_a_shot_in_that_step():
    history, _, _ = step_outcome(START, PB, PS)
    assert not available_actions(history, HUMAN)[SH]
    history, robot_did, human_did = step_outcome(history, AB, SH)
    assert (robot_did, human_did) == (AB, None)
    assert available_actions(history, HUMAN)[SH]


def test_an_agent_positioned_for_both_roles_deadlocks_the_round():
    history = START
    for action in (PB, PS, AB):
        history, _, _ = step_outcome(history, action, WAIT)
    for agent in (ROBOT, HUMAN):
        assert available_actions(history, agent) == (False, False, True, False, False)


# -- optimum, features, sampler --------------------------------------------------------------------


def brute_force_optimum(config, horizon):
    best = -np.inf

    def walk(done, steps_left, total):
        nonlocal best
        if finished(done) or steps_left == 0:
            best = max(best, total)
            return
        for a_r, a_h in legal_joint(done):
            after, reward = step_reward(done, a_r, a_h, config.robot_values, config.human_values)
            walk(after, steps_left - 1, total + reward)

    walk(EMPTY, horizon, 0.0)
    return best


@given(configs(), st.integers(1, 4))
def test_optimum_equals_brute_force_enumeration(config, horizon):
    game = space_fortress_game(config, horizon=horizon)
    expected = brute_force_optimum(config, horizon)
    assert optimal_return(game, config.true_hypothesis) == pytest.approx(expected, abs=1e-9)


def test_figure_11_optimum_by_hand():
    # The human baits (9 + 9) while the robot positions to shoot (2) in the second step and
    # shoots (2) in the third; two steps cost 2 each and the shooting step costs nothing.
    assert optimal_return(figure_11_game(), 0) == pytest.approx(18.0)


@given(configs())
def test_composite_reward_is_linear_in_the_reward_features(config):
    game = space_fortress_game(config, step_cost=-2.0)
    weights = np.array([*config.robot_values, *config.human_values, -2.0, 2.0])
    reachable = game.T > 0
    composite = game.composite_reward(config.true_hypothesis)
    assert np.allclose((game.reward_features @ weights)[reachable], composite[reachable])
    assert len(game.feature_names) == weights.size


def test_sampler_draws_a_role_lover_and_its_mirror(rng):
    human_roles, robot_roles = set(), set()
    for _ in range(200):
        config = sample_configuration(rng)
        bait_lover, shooter_lover = config.hypotheses
        assert shooter_lover == tuple(reversed(bait_lover))
        assert all(v == int(v) for v in (*bait_lover, *config.robot_values))
        assert all(6 <= v < 10 for v in bait_lover[:2]) and all(-3 <= v < 3 for v in bait_lover[2:])
        human_roles.add(config.true_hypothesis)
        robot = config.robot_values
        leaning = "bait" if min(robot[:2]) >= 6 else "shoot"
        favoured, other = (robot[:2], robot[2:]) if leaning == "bait" else (robot[2:], robot[:2])
        assert all(6 <= v < 10 for v in favoured) and all(-3 <= v < 3 for v in other)
        robot_roles.add(leaning)
    assert human_roles == {0, 1} and robot_roles == {"bait", "shoot"}


def test_sampler_is_reproducible_from_its_rng():
    assert sample_configuration(np.random.default_rng(5)) == sample_configuration(np.random.default_rng(5))


def test_the_metric_offset_keeps_every_shifted_return_positive(rng):
    for _ in range(20):
        config = sample_configuration(rng)
        game = space_fortress_game(config)
        theta = config.true_hypothesis
        worst = -backward_induction(game, -game.expected_composite_reward[theta], gamma=1.0)[0].max(
            axis=(1, 2)
        )
        assert worst[game.initial_state] + game.metric_offset > 0
        assert optimal_return(game, theta) + game.metric_offset > 0


# -- every robot and human plays it unchanged ---------------------------------------------------------


@pytest.mark.parametrize("make_robot", [bal, baisl])
@pytest.mark.parametrize("make_human", [optimistic_human, expected_reward_human])
@pytest.mark.parametrize("beta", [float("inf"), 1.0])
def test_robots_and_humans_play_random_configurations_by_the_naive_rules(make_robot, make_human, beta):
    rng = np.random.default_rng(2024)
    for _ in range(2):
        config = sample_configuration(rng)
        game = space_fortress_game(config)
        theta = config.true_hypothesis
        robot = make_robot(game)
        result = interact(game, theta, robot, make_human(game, theta, beta=beta), rounds=2, rng=rng)
        belief = [0.5, 0.5]
        for played in result.rounds:
            done, total = EMPTY, 0.0
            for record in played.steps:
                step = record.step
                assert legal(done, 0, step.robot_action) and legal(done, 1, step.human_action)
                done, reward = step_reward(
                    done, step.robot_action, step.human_action, config.robot_values, config.human_values
                )
                total += reward
                # The belief the robot decided with is the naive BIRL update of the human's actions so far.
                assert np.allclose(record.decision.belief, belief, atol=1e-12)
                belief = naive.observe(game, robot.lam, robot.beta, belief, step.state, step.human_action)
            assert played.team_return == pytest.approx(total)
            assert played.ended == finished(done)


# -- Figure 11 -----------------------------------------------------------------------------------------


def first_decision(robot, game):
    return robot.decide(robot.start_round(robot.initial_state()), game.initial_state)


def test_figure_11_bal_goes_straight_for_the_bait_role():
    game = figure_11_game()
    assert first_decision(bal(game), game).action == PB


def test_figure_11_paper_literal_miss_baisl_with_its_defaults_also_takes_the_bait_role():
    game = figure_11_game()
    learner, seeker = first_decision(bal(game), game), first_decision(baisl(game), game)
    # Waiting (or positioning to shoot) leaves the human the informative choice between the two
    # positions; positioning to bait makes the human's next choice say less.
    assert seeker.alpha == 1.0
    gain = seeker.information_gain
    assert gain[WAIT] == pytest.approx(gain[PS]) and gain[WAIT] > gain[PB] > 0
    # But a wait that the human does not answer by baiting costs a step, and the boost is too small.
    reward_gap = learner.scores[PB] - learner.scores[WAIT]
    assert 10.0 * (gain[WAIT] - gain[PB]) < reward_gap
    assert seeker.action == PB
    result = interact(game, 0, baisl(game), optimistic_human(game, 0), rounds=1, rng=np.random.default_rng(0))
    # With the robot holding the bait role the best the team can still do is 2 points.
    assert result.returns[0] <= 2.0 < result.optimum


def test_figure_11_story_plays_out_once_the_boost_outweighs_the_reward_gap():
    game = figure_11_game()
    learner, seeker = first_decision(bal(game), game), first_decision(baisl(game), game)
    gain = seeker.information_gain
    threshold = (learner.scores[PB] - learner.scores[WAIT]) / (gain[WAIT] - gain[PB])
    robot = baisl(game, info_gain_weight=1.5 * threshold)
    assert first_decision(robot, game).action == WAIT
    result = interact(game, 0, robot, optimistic_human(game, 0), rounds=1, rng=np.random.default_rng(0))
    steps = result.rounds[0].steps
    assert steps[0].step.human_action == PB
    assert steps[1].decision.belief[0] > 0.5
    assert result.returns[0] == pytest.approx(result.optimum)


@pytest.mark.parametrize(("beta", "threshold"), [(1.0, 106.0), (2.0, 31.0), (5.0, 11.6), (10.0, 10.1)])
def test_figure_11_the_information_weight_at_which_baisl_waits_falls_with_the_robots_beta(beta, threshold):
    # One observation moves the log-odds by β(2λ - 1): a sharper model of the human learns more from
    # a step, so a smaller weight makes the information worth a step. The weight at which waiting
    # overtakes positioning to bait, (reward gap) / (information gap), from the naive Eqs. 4 and 6:
    game = figure_11_game()
    belief, s0 = [0.5, 0.5], game.initial_state
    _, reward_scores = naive.bayesian_scores(game, 0.9, beta, 1.0, belief, 0, s0)
    gain = {a: naive.information_gain(game, 0.9, beta, belief, s0, a) for a in (PB, WAIT)}
    weight = (reward_scores[PB] - reward_scores[WAIT]) / (gain[WAIT] - gain[PB])
    assert weight == pytest.approx(threshold, rel=0.01)
    waits = first_decision(baisl(game, beta=beta, info_gain_weight=weight * 1.01), game)
    bait = first_decision(baisl(game, beta=beta, info_gain_weight=weight * 0.99), game)
    assert (waits.action, bait.action) == (WAIT, PB)


def test_figure_11_reproduces_with_a_slight_robot_preference_and_the_authors_beta():
    # The figure's story with the robot's preference slight (bait 3, shoot 2 rather than 6 and 2),
    # the authors' robot β = 5 and their weight w = 10: BaISL waits, the bait-loving human shows its
    # preference by positioning to bait, and the team reaches the optimum of 18; BaL goes straight
    # for the bait role, and the human, left the shooter's role it values at -3 (below the step cost
    # of waiting), never shoots: the round stalls at the 21-step cut with -39.
    config = dataclasses.replace(FIGURE_11_CONFIG, robot_values=(3.0, 3.0, 2.0, 2.0))
    game = space_fortress_game(config)
    human = optimistic_human(game, 0)
    seeker = baisl(game, beta=5.0, info_gain_weight=10.0)
    learner = bal(game, beta=5.0)
    assert first_decision(seeker, game).action == WAIT
    assert first_decision(learner, game).action == PB
    found = interact(game, 0, seeker, human, rounds=1, rng=np.random.default_rng(0)).rounds[0]
    assert found.steps[0].step.human_action == PB and found.steps[1].decision.belief[0] > 0.5
    assert found.ended and found.team_return == optimal_return(game, 0) == 18.0
    missed = interact(game, 0, learner, human, rounds=1, rng=np.random.default_rng(0)).rounds[0]
    assert not missed.ended and missed.team_return == -39.0
    # At the paper's β = 1 the same robot does not wait (the weight would have to be far above 10).
    assert first_decision(baisl(game, beta=1.0, info_gain_weight=10.0), game).action == PB


# -- invalid parameters ----------------------------------------------------------------------------------


def test_invalid_parameters_raise_value_errors():
    config = FIGURE_11_CONFIG
    with pytest.raises(ValueError, match="robot_values has 3 entries for 4 task actions"):
        space_fortress_game(dataclasses.replace(config, robot_values=(1.0, 2.0, 3.0)))
    with pytest.raises(ValueError, match="human_values must be finite"):
        bad = (np.nan, 1.0, 1.0, 1.0)
        space_fortress_game(dataclasses.replace(config, human_values=bad, hypotheses=(bad,)))
    with pytest.raises(ValueError, match="true values must be one of the hypotheses"):
        space_fortress_game(dataclasses.replace(config, hypotheses=((0.0, 0.0, 0.0, 0.0),)))
    with pytest.raises(ValueError, match="one value per task action"):
        space_fortress_game(dataclasses.replace(config, hypotheses=(config.human_values, (1.0,))))
    with pytest.raises(ValueError, match="step_cost must be finite"):
        space_fortress_game(config, step_cost=float("inf"))
    with pytest.raises(ValueError, match="horizon must be at least 1"):
        space_fortress_game(config, horizon=0)
    with pytest.raises(ValueError, match="agent must be ROBOT"):
        available_actions(START, 0)
    with pytest.raises(ValueError, match="a history names an owner"):
        available_actions((0, 0, 3, 0), ROBOT)
    with pytest.raises(ValueError, match="a_h 5 is not an action index"):
        step_outcome(START, WAIT, 5)
    with pytest.raises(ValueError, match="one entry per task action"):
        mirror((1.0, 2.0))


def test_the_game_carries_its_settings_and_histories():
    game = space_fortress_game(FIGURE_11_CONFIG, gamma=0.5, name="x")
    assert (game.name, game.gamma, game.robot_noop, game.human_noop) == ("x", 0.5, WAIT, WAIT)
    assert game.metadata["histories"] == reachable_histories()
    assert figure_11_game().name == "team space fortress (figure 11)"
    # A human that may not wait chooses among the task actions while one is available.
    human = optimistic_human(game, 0, beta=1.0, may_noop=False)
    assert human.policy(human.initial_state(), game.initial_state)[WAIT] == 0.0
