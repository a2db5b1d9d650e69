import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.domains.decluttering import dishwasher_game
from study.game import ICPLGame
from study.planning import backward_induction, belief_expected_reward, optimal_return
from tests import naive
from tests.strategies import declutter_cases, games


def _fields(game: ICPLGame) -> dict:
    return {f.name: getattr(game, f.name) for f in dataclasses.fields(game)}


@given(declutter_cases())
def test_transition_rows_sum_to_one_and_terminals_absorb(case):
    game, *_ = case
    assert np.allclose(game.T.sum(axis=-1), 1.0)
    assert np.all(game.T >= 0)
    for s in np.flatnonzero(game.terminal):
        assert np.all(game.T[s, :, :, s] == 1.0)
        assert np.all(game.expected_composite_reward[:, s] == 0.0)


def test_arrays_are_read_only():
    game = dishwasher_game()
    with pytest.raises(ValueError, match="read-only"):
        game.T[0, 0, 0, 0] = 0.5
    with pytest.raises(ValueError, match="read-only"):
        game.expected_composite_reward[0, 0, 0, 0] = 1.0
    assert not game.available_joint.flags.writeable


def test_construction_copies_and_converts_its_arrays():
    # Integer rewards and 0/1 masks are converted; the caller's arrays stay its own and writable.
    fields = _fields(dishwasher_game())
    R_task = fields["R_task"].astype(int)
    available = fields["available_robot"].astype(int)
    features = fields["reward_features"].astype(int)
    game = ICPLGame(**{**fields, "R_task": R_task, "available_robot": available, "reward_features": features})
    assert game.R_task.dtype == np.float64 and game.available_robot.dtype == np.bool_
    assert game.reward_features.dtype == np.float64
    T = fields["T"].copy()
    game = ICPLGame(**{**fields, "T": T})
    assert T.flags.writeable and not np.shares_memory(T, game.T)
    T[0, 0, 0] = 0.0
    assert game.T[0, 0, 0].sum() == 1.0


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("R_task", np.zeros((3, 3, 3, 3)), r"R_task must have shape \(8, 3, 3, 8\)"),
        ("R_human", np.zeros((2, 8, 3, 8)), r"R_human must have shape \(Θ, 8, 3, 3, 8\)"),
        ("available_robot", np.ones((8, 2), dtype=bool), r"available_robot must have shape \(8, 3\)"),
        ("terminal", np.zeros(7, dtype=bool), r"terminal must have shape \(8,\)"),
        ("T", np.zeros((8, 3, 3)), r"T must have axes"),
        ("initial_state", 8, "initial_state 8"),
        ("horizon", 0, "horizon must be at least 1"),
        ("gamma", 1.5, "gamma must lie in"),
        ("robot_actions", ("a", "b"), "robot_actions has 2 entries, expected 3"),
        ("human_noop", 5, "human_noop 5"),
        ("human_noop", 3, r"human_noop 3 is not an action index in \[0, 3\)"),
        ("robot_noop", -1, r"robot_noop -1 is not an action index in \[0, 3\)"),
        ("R_human", np.zeros((0, 8, 3, 3, 8)), r"R_human must have shape \(Θ, 8, 3, 3, 8\) with Θ > 0"),
        ("R_human", np.zeros((2, 8, 3, 3, 7)), r"R_human must have shape"),
        ("R_human", np.zeros((2, 8, 3, 3)), r"R_human must have shape"),
        ("metric_offset", float("inf"), "metric_offset must be finite, got inf"),
        ("gamma", -0.1, r"gamma must lie in \[0, 1\], got -0.1"),
        ("reward_features", np.zeros((8, 3, 3, 8)), r"reward_features must have shape \(8, 3, 3, 8, 'F'\)"),
        ("reward_features", np.zeros((8, 3, 3, 7, 5)), r"reward_features must have shape"),
        ("feature_names", ("a",), "feature_names has 1 entries for 5 features"),
    ],
)
def test_construction_rejects_bad_arrays(field, value, message):
    fields = _fields(dishwasher_game())
    fields[field] = value
    with pytest.raises(ValueError, match=message):
        ICPLGame(**fields)


@pytest.mark.parametrize(
    ("shape", "message"),
    [
        ((3, 2, 2, 4), r"T must have shape \(S, A_r, A_h, S\) with S, A > 0, got \(3, 2, 2, 4\)"),
        ((0, 2, 2, 0), r"with S, A > 0, got \(0, 2, 2, 0\)"),
        ((3, 0, 2, 3), r"with S, A > 0, got \(3, 0, 2, 3\)"),
        ((3, 2, 0, 3), r"with S, A > 0, got \(3, 2, 0, 3\)"),
    ],
)
def test_the_transition_needs_states_and_actions_on_both_sides(shape, message):
    fields = _fields(dishwasher_game())
    fields.update(T=np.zeros(shape), R_task=np.zeros(shape), R_robot=np.zeros(shape))
    with pytest.raises(ValueError, match=message):
        ICPLGame(**fields)


@pytest.mark.parametrize("side", ["available_robot", "available_human"])
def test_every_state_needs_an_action_for_each_agent(side):
    fields = _fields(dishwasher_game())
    mask = fields[side].copy()
    mask[1] = False  # one state only: the others still have theirs
    fields[side] = mask
    with pytest.raises(ValueError, match=r"^every state needs at least one available action for each agent$"):
        ICPLGame(**fields)


def test_a_discount_of_zero_and_the_last_action_as_no_op_are_allowed():
    fields = _fields(dishwasher_game())
    assert ICPLGame(**{**fields, "gamma": 0.0}).gamma == 0.0
    assert ICPLGame(**{**fields, "human_noop": 2, "robot_noop": 0}).human_noop == 2


def test_check_state_accepts_exactly_the_state_indices():
    game = dishwasher_game()
    game.check_state(game.n_states - 1)
    for s in (-1, game.n_states):
        with pytest.raises(ValueError, match=f"state {s} is not a state index in \\[0, 8\\)"):
            game.check_state(s)


def test_construction_rejects_improper_probabilities():
    fields = _fields(dishwasher_game())
    T = fields["T"].copy()
    T[0, 0, 0] *= 0.5
    fields["T"] = T
    with pytest.raises(ValueError, match="rows must sum to one"):
        ICPLGame(**fields)
    T = fields["T"].copy()
    T[0, 0, 0, :2] = [1.5, -0.5]
    T[0, 0, 0, 2:] = 0.0
    fields["T"] = T
    with pytest.raises(ValueError, match="negative probabilities"):
        ICPLGame(**fields)


def test_construction_rejects_rewards_out_of_terminal_states():
    fields = _fields(dishwasher_game())
    R = fields["R_task"].copy()
    end = int(np.flatnonzero(fields["terminal"])[0])
    R[end, 0, 0, end] = 1.0
    fields["R_task"] = R
    with pytest.raises(ValueError, match="R_task must be zero from terminal states"):
        ICPLGame(**fields)
    fields = _fields(dishwasher_game())
    R = fields["R_human"].copy()
    R[1, end, 0, 0, end] = 1.0
    fields["R_human"] = R
    with pytest.raises(ValueError, match=r"^R_human must be zero from terminal states$"):
        ICPLGame(**fields)
    fields = _fields(dishwasher_game())
    T = fields["T"].copy()
    T[end, 0, 0] = 0.0
    T[end, 0, 0, end + 1] = 1.0
    fields["T"] = T
    with pytest.raises(ValueError, match=r"^terminal states must be absorbing$"):
        ICPLGame(**fields)


@pytest.mark.parametrize("field", ["T", "R_task", "R_robot", "R_human", "reward_features"])
def test_construction_rejects_values_that_are_not_finite(field):
    fields = _fields(dishwasher_game())
    array = fields[field].copy()
    array.flat[0] = np.nan
    fields[field] = array
    with pytest.raises(ValueError, match=f"^{field} must be finite$"):
        ICPLGame(**fields)


@given(declutter_cases(), st.tuples(*(st.sampled_from([0.5, 1.0, 2.0, 3.0]),) * 3))
def test_composite_and_expected_rewards_match_the_naive_sums(case, weights):
    game, *_ = case
    game = dataclasses.replace(game, composite_weights=weights)
    for theta in range(game.n_hypotheses):
        C = game.composite_reward(theta)
        for s, a_r, a_h in itertools.product(
            range(game.n_states), range(game.n_robot_actions), range(game.n_human_actions)
        ):
            for s2 in range(game.n_states):
                assert C[s, a_r, a_h, s2] == pytest.approx(naive.composite(game, theta, s, a_r, a_h, s2))
            assert game.expected_composite_reward[theta, s, a_r, a_h] == pytest.approx(
                naive.expected_composite(game, theta, s, a_r, a_h)
            )
    w_task, w_robot, w_human = weights
    s, a_r, a_h = game.initial_state, 0, 0
    known = sum(
        game.T[s, a_r, a_h, s2]
        * (w_task * game.R_task[s, a_r, a_h, s2] + w_robot * game.R_robot[s, a_r, a_h, s2])
        for s2 in range(game.n_states)
    )
    assert game.expected_known_reward[s, a_r, a_h] == pytest.approx(known)
    assert game.expected_human_reward[0, s, a_r, a_h] == pytest.approx(
        w_human
        * sum(game.T[s, a_r, a_h, s2] * game.R_human[0, s, a_r, a_h, s2] for s2 in range(game.n_states))
    )
    with pytest.raises(ValueError, match=f"hypothesis index {game.n_hypotheses}"):
        game.composite_reward(game.n_hypotheses)


@given(games(horizon=4), st.sampled_from([1.0, 0.99, 0.8]), st.integers(0, 2**31 - 1))
def test_backward_induction_matches_the_naive_time_indexed_recursion(case, gamma, seed):
    game, _ = case
    belief = np.random.default_rng(seed).dirichlet(np.ones(game.n_hypotheses))
    Q = backward_induction(game, belief_expected_reward(game, belief), gamma=gamma)
    expected = naive.q_values(game, lambda s, a_r, a_h: naive.belief_reward(game, belief, s, a_r, a_h), gamma)
    assert Q.shape == (game.horizon, *game.available_joint.shape)
    for t in range(game.horizon):
        for s in range(game.n_states):
            for (a_r, a_h), value in expected[t][s].items():
                assert Q[t, s, a_r, a_h] == pytest.approx(value, abs=1e-9)
            assert np.all(Q[t, s][~game.available_joint[s]] == -np.inf)


@given(games(horizon=4))
def test_the_optimum_and_the_best_return_with_a_waiting_robot_match_the_naive_ones(case):
    game, theta = case
    assert optimal_return(game, theta) == pytest.approx(naive.optimum(game, theta), abs=1e-9)
    noop = game.robot_noop
    waiting = dataclasses.replace(
        game, available_robot=np.eye(game.n_robot_actions, dtype=bool)[[noop] * game.n_states]
    )
    assert optimal_return(game, theta, robot_action=noop) == pytest.approx(
        naive.optimum(waiting, theta), abs=1e-9
    )
    everywhere = [a for a in range(game.n_robot_actions) if game.available_robot[:, a].all()]
    somewhere = [a for a in range(game.n_robot_actions) if a not in everywhere]
    for a in everywhere:  # action 0 included for the arbitrary games
        held = dataclasses.replace(
            game, available_robot=np.eye(game.n_robot_actions, dtype=bool)[[a] * game.n_states]
        )
        assert optimal_return(game, theta, robot_action=a) == pytest.approx(
            naive.optimum(held, theta), abs=1e-9
        )
    for a in [*somewhere, -1, game.n_robot_actions]:
        with pytest.raises(ValueError, match="not available in every state"):
            optimal_return(game, theta, robot_action=a)


def test_dishwasher_steps_carry_the_rewards_printed_in_figure_6():
    # Figure 6: "the team gets +1 reward for loading any object. The robot's individual reward is +7
    # for the cup, and +4 for the bowl. The human's individual reward is +10 for the cup, and +4 for
    # the bowl"; without information gain "8 + 9 + 5 = 22", with it "16 + 9 = 25".
    game = dishwasher_game()
    cup, bowl, wait = 0, 1, 2
    s0 = game.initial_state
    reward = game.expected_composite_reward[0, s0]
    assert reward[cup, wait] == 8.0  # the robot's cup: 7 + 1
    assert reward[wait, bowl] == 5.0  # a bowl for the human: 4 + 1
    assert reward[bowl, cup] == 16.0  # "16": the human's cup (10 + 1) and the robot's bowl (4 + 1)
    assert reward[cup, bowl] == 8.0 + 5.0

    # The two plays the figure contrasts, under the true values, step by step from the arrays.
    def play(joint_steps):
        s, total = s0, 0.0
        for a_r, a_h in joint_steps:
            s2 = int(np.argmax(game.T[s, a_r, a_h]))
            total += game.composite_reward(0)[s, a_r, a_h, s2]
            s = s2
        assert game.terminal[s]
        return total

    without = play([(cup, bowl), (bowl, bowl)])
    with_gain = play([(bowl, cup), (bowl, bowl)])
    # The figure's totals (22 and 25) charge a step cost to some steps and not others (its "9" is two
    # bowls, 5 + 5, less one); the dishwasher has no step cost, so the totals are 23 and 26. The
    # difference, the figure's point, is the printed one.
    assert (without, with_gain) == (23.0, 26.0)
    assert with_gain - without == 25 - 22
    assert optimal_return(game, 0) == with_gain


def test_backward_induction_checks_the_reward_shape():
    game = dishwasher_game()
    with pytest.raises(ValueError, match=r"^expected_reward must have shape \(8, 3, 3\), got \(2,\)$"):
        backward_induction(game, np.zeros(2), gamma=1.0)
