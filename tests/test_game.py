import dataclasses

import numpy as np
import pytest
from hypothesis import given

from study.domains.decluttering import DISHWASHER_CONFIG, DISHWASHER_PRESET, dishwasher_game
from study.game import ICPLGame
from tests.strategies import declutter_cases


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
    ],
)
def test_construction_rejects_bad_arrays(field, value, message):
    fields = _fields(dishwasher_game())
    fields[field] = value
    with pytest.raises(ValueError, match=message):
        ICPLGame(**fields)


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


def test_composite_reward_is_the_sum_of_the_three_components():
    game = dishwasher_game()
    for theta in range(game.n_hypotheses):
        expected = game.R_task + game.R_robot + game.R_human[theta]
        assert np.array_equal(game.composite_reward(theta), expected)
    with pytest.raises(ValueError, match="hypothesis index 2"):
        game.composite_reward(2)


def test_dishwasher_matches_figure_6():
    game = dishwasher_game()
    assert DISHWASHER_PRESET.per_object == 1.0 and DISHWASHER_PRESET.step_cost == 0.0
    assert game.state_names[game.initial_state] == "1,3"
    assert game.hypothesis_names == ("10,4", "4,10")
    assert DISHWASHER_CONFIG.robot_values == (7.0, 4.0)
