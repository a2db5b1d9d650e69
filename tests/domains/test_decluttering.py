import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given

from study.domains.decluttering import (
    PAPER_TYPES,
    PRESETS,
    DeclutterConfig,
    ObjectType,
    declutter_game,
    dishwasher_game,
    distinct_permutations,
    get_preset,
    sample_configuration,
    step_outcome,
)
from study.planning import optimal_return
from tests.strategies import declutter_cases

HEAVY = ObjectType("heavy", heavy=True, fragile=False)
LIGHT = ObjectType("light", heavy=False, fragile=True)


def rules(counts, types, a_r, a_h, contested):
    """Section 5's dynamics again, without ``step_outcome``: (next counts, robot's type, human's type).

    Action ``k < K`` reaches for an object of type ``k``, ``K`` is No-Op. A heavy object moves only
    when both reach for its type; then both are paid for it. A light object is removed by whoever
    reaches for it; when both reach for the last one of a type, the agent ``contested`` names gets it.
    """
    n = len(types)
    wants = {"robot": a_r if a_r < n else None, "human": a_h if a_h < n else None}
    left = list(counts)
    got = {"robot": None, "human": None}
    if wants["robot"] is not None and wants["robot"] == wants["human"] and types[wants["robot"]].heavy:
        k = wants["robot"]
        if counts[k] >= 1:
            left[k] -= 1
            got = {"robot": k, "human": k}
        return tuple(left), got["robot"], got["human"]
    light = {who: k for who, k in wants.items() if k is not None and not types[k].heavy and counts[k] >= 1}
    if len(light) == 2 and light["robot"] == light["human"] and counts[light["robot"]] == 1:
        light = {contested: light[contested]}
    for who, k in light.items():
        left[k] -= 1
        got[who] = k
    return tuple(left), got["robot"], got["human"]


@given(declutter_cases())
def test_the_arrays_follow_the_rules_in_every_state(case):
    game, config, types, preset = case
    n = len(types)
    counts_of = [tuple(int(c) for c in name.split(",")) for name in game.state_names]
    index = {c: i for i, c in enumerate(counts_of)}
    assert set(counts_of) == set(itertools.product(*(range(c + 1) for c in config.counts)))
    assert counts_of[game.initial_state] == config.counts
    for s, counts in enumerate(counts_of):
        assert game.terminal[s] == (sum(counts) == 0)
        expected = [counts[k] >= 1 for k in range(n)] + [True]
        assert game.available_robot[s].tolist() == expected == game.available_human[s].tolist()
        for a_r, a_h in itertools.product(range(n + 1), repeat=2):
            left, robot_got, human_got = rules(counts, types, a_r, a_h, preset.contested)
            s2 = index[left]
            assert game.T[s, a_r, a_h, s2] == 1.0
            if game.terminal[s]:
                assert s2 == s
                continue
            removed = sum(counts) - sum(left)
            assert game.R_task[s, a_r, a_h, s2] == pytest.approx(
                preset.per_object * removed + preset.step_cost
            )
            robot_value = config.robot_values[robot_got] if robot_got is not None else 0.0
            assert game.R_robot[s, a_r, a_h, s2] == pytest.approx(robot_value)
            for q, hypothesis in enumerate(config.hypotheses):
                human_value = hypothesis[human_got] if human_got is not None else 0.0
                assert game.R_human[q, s, a_r, a_h, s2] == pytest.approx(human_value)


def test_heavy_object_moves_only_when_both_choose_it():
    types = (HEAVY, LIGHT)
    assert step_outcome((1, 1), 0, 0, types, "human") == ((0, 1), 0, 0)
    assert step_outcome((1, 1), 0, 2, types, "human") == ((1, 1), None, None)
    assert step_outcome((1, 1), 2, 0, types, "robot") == ((1, 1), None, None)
    assert step_outcome((1, 1), 0, 1, types, "human") == ((1, 0), None, 1)


@pytest.mark.parametrize("contested", ["human", "robot"])
def test_contested_last_light_object_goes_to_the_named_agent(contested):
    types = (LIGHT,)
    left, robot_removed, human_removed = step_outcome((1,), 0, 0, types, contested)
    assert left == (0,)
    assert (robot_removed, human_removed) == ((None, 0) if contested == "human" else (0, None))
    assert step_outcome((2,), 0, 0, types, contested) == ((0,), 0, 0)


def test_individual_rewards_follow_the_contested_rule_in_the_arrays():
    config = DeclutterConfig((5.0,), (3.0,), (1,), ((5.0,),))
    for contested, robot_gets, human_gets in (("human", 0.0, 5.0), ("robot", 3.0, 0.0)):
        preset = dataclasses.replace(PRESETS["paper"], contested=contested)
        game = declutter_game(config, preset=preset, types=(LIGHT,))
        s, end = game.initial_state, int(np.flatnonzero(game.terminal)[0])
        assert game.R_robot[s, 0, 0, end] == robot_gets
        assert game.R_human[0, s, 0, 0, end] == human_gets
        assert game.R_task[s, 0, 0, end] == preset.per_object + preset.step_cost


def test_unavailable_actions_are_the_types_that_are_gone():
    config = DeclutterConfig(
        (1.0, 2.0, 3.0), (3.0, 2.0, 1.0), (1, 0, 2), distinct_permutations((1.0, 2.0, 3.0))
    )
    game = declutter_game(config, preset=PRESETS["paper"])
    s = game.initial_state
    assert game.available_robot[s].tolist() == [True, False, True, True]
    assert game.available_human[s].tolist() == [True, False, True, True]
    end = int(np.flatnonzero(game.terminal)[0])
    assert game.available_robot[end].tolist() == [False, False, False, True]


def test_sampler_follows_section_5(rng):
    for name, preset in PRESETS.items():
        for _ in range(50):
            config = sample_configuration(rng, preset, (1, 2, 1))
            assert sorted(config.robot_values) == sorted(config.human_values)
            assert config.human_values in config.hypotheses
            assert len(set(config.hypotheses)) == len(config.hypotheses)
            assert all(sorted(h) == sorted(config.human_values) for h in config.hypotheses)
            low, high = preset.value_low, preset.value_high
            assert all(low <= v < high for v in config.human_values), name
            if preset.integer_values:
                assert all(v == int(v) for v in config.human_values)
    continuous = sample_configuration(rng, PRESETS["paper"])
    assert len(continuous.hypotheses) == 6


def test_sampler_is_reproducible_from_its_rng():
    a = sample_configuration(np.random.default_rng(7), PRESETS["paper"])
    b = sample_configuration(np.random.default_rng(7), PRESETS["paper"])
    assert a == b


def test_invalid_parameters_raise_value_errors():
    config = sample_configuration(np.random.default_rng(0), PRESETS["paper"])
    with pytest.raises(ValueError, match="unknown preset 'nope'"):
        get_preset("nope")
    with pytest.raises(ValueError, match="counts must be non-negative"):
        declutter_game(dataclasses.replace(config, counts=(1, -1, 1)), preset=PRESETS["paper"])
    with pytest.raises(ValueError, match="counts has 2 entries for 3 object types"):
        declutter_game(dataclasses.replace(config, counts=(1, 1)), preset=PRESETS["paper"])
    with pytest.raises(ValueError, match="true values must be one of the hypotheses"):
        declutter_game(dataclasses.replace(config, hypotheses=((0.0, 0.0, 0.0),)), preset=PRESETS["paper"])
    with pytest.raises(ValueError, match="contested must be one of"):
        declutter_game(config, preset=dataclasses.replace(PRESETS["paper"], contested="nobody"))


def _brute_force_optimum(config, types, preset) -> float:
    """Best undiscounted composite return over every joint action sequence, from ``rules``."""
    n_types = len(types)
    theta = config.human_values
    best = -np.inf

    def walk(counts, steps_left, total):
        nonlocal best
        if sum(counts) == 0 or steps_left == 0:
            best = max(best, total)
            return
        options = [a for a in range(n_types) if counts[a] > 0] + [n_types]
        for a_r, a_h in itertools.product(options, repeat=2):
            left, robot_removed, human_removed = rules(counts, types, a_r, a_h, preset.contested)
            reward = preset.per_object * (sum(counts) - sum(left)) + preset.step_cost
            reward += config.robot_values[robot_removed] if robot_removed is not None else 0.0
            reward += theta[human_removed] if human_removed is not None else 0.0
            walk(left, steps_left - 1, total + reward)

    walk(config.counts, preset.horizon, 0.0)
    return best


@given(declutter_cases(max_types=3, max_count=2, horizon=3))
def test_optimum_equals_brute_force_enumeration(case):
    game, config, types, preset = case
    expected = _brute_force_optimum(config, types, preset)
    assert optimal_return(game, config.true_hypothesis) == pytest.approx(expected, abs=1e-9)


def test_optimum_on_the_paper_types_by_hand():
    # Human values 9/5/2 and robot values 2/9/5 for heavy-fragile, heavy-non-fragile, light-fragile.
    # Each heavy lift takes both arms for a step: 2 + 9 + 2 = 13 and 2 + 5 + 9 = 16; the light object
    # is worth more to the robot (2 + 5 = 7) and needs a third step. Three steps cost 3: 33 in all.
    config = DeclutterConfig(
        (9.0, 5.0, 2.0), (2.0, 9.0, 5.0), (1, 1, 1), distinct_permutations((9.0, 5.0, 2.0))
    )
    game = declutter_game(config, preset=PRESETS["paper"], types=PAPER_TYPES)
    assert optimal_return(game, config.true_hypothesis) == pytest.approx(33.0)


@given(declutter_cases())
def test_composite_reward_is_linear_in_the_reward_features(case):
    game, config, types, preset = case
    theta = config.true_hypothesis
    weights = np.array(
        [
            *(
                preset.per_object * (0.5 if t.heavy else 1.0) + v
                for t, v in zip(types, config.robot_values, strict=True)
            ),
            *(
                preset.per_object * (0.5 if t.heavy else 1.0) + v
                for t, v in zip(types, config.human_values, strict=True)
            ),
            preset.step_cost,
        ]
    )
    reachable = game.T > 0
    assert np.allclose((game.reward_features @ weights)[reachable], game.composite_reward(theta)[reachable])


def test_the_sampler_takes_any_number_of_types_but_none():
    one = sample_configuration(np.random.default_rng(1), PRESETS["authors-code"], (3,))
    assert len(one.human_values) == 1 and one.counts == (3,) and one.hypotheses == (one.human_values,)
    assert all(isinstance(v, float) for v in one.human_values)
    with pytest.raises(ValueError, match="counts must name at least one object type"):
        sample_configuration(np.random.default_rng(1), PRESETS["paper"], ())


def test_the_dishwasher_is_named():
    assert dishwasher_game().name == "dishwasher"
    assert dishwasher_game().hypothesis_names == ("10,4", "4,10")


def test_the_game_carries_its_settings_and_rejects_what_it_cannot_build():
    config = DeclutterConfig(
        (1.0, 2.0, 3.0), (3.0, 2.0, 1.0), (1, 0, 2), distinct_permutations((1.0, 2.0, 3.0))
    )
    game = declutter_game(config, preset=dataclasses.replace(PRESETS["paper"], gamma=0.5), name="x")
    assert (game.name, game.gamma, game.horizon) == ("x", 0.5, 21)
    assert game.metadata["counts"] == (1, 0, 2) and game.metadata["types"] == PAPER_TYPES
    assert game.metadata["states"][game.initial_state] == (1, 0, 2)
    with pytest.raises(ValueError, match=r"^every hypothesis needs one value per object type \(3\)$"):
        declutter_game(
            dataclasses.replace(config, hypotheses=(config.human_values, (1.0,))), preset=PRESETS["paper"]
        )
    with pytest.raises(ValueError, match=r"^contested must be one of \('human', 'robot'\), got 'nobody'$"):
        step_outcome((1,), 0, 0, (LIGHT,), "nobody")


def test_states_and_hypotheses_are_numbered_as_stored_steps_name_them():
    # A stored step names its states (state_before, state_after) and the belief's hypotheses by
    # index, so the numbering is part of the stored data: a state is its counts read as a
    # mixed-radix number, the last object type the least significant digit, and the hypotheses
    # are the distinct permutations in the order itertools.permutations meets them.
    config = DeclutterConfig(
        (3.0, 5.0, 5.0), (1.0, 2.0, 3.0), (1, 2, 2), distinct_permutations((3.0, 5.0, 5.0))
    )
    game = declutter_game(config, preset=get_preset("paper"))
    states = list(itertools.product(range(2), range(3), range(3)))
    assert game.state_names == tuple(",".join(map(str, c)) for c in states)
    assert game.initial_state == 1 * 9 + 2 * 3 + 2
    assert game.state_names[:4] == ("0,0,0", "0,0,1", "0,0,2", "0,1,0")
    assert game.hypothesis_names == ("3,5,5", "5,3,5", "5,5,3")
    assert [int(s) for s in np.flatnonzero(game.terminal)] == [0]
