"""The abstraction test of issue 3: every robot and every simulated human runs, unchanged, on every domain."""

import functools

import numpy as np
import pytest

from study.choice import tied_best
from study.domains.decluttering import PRESETS, declutter_game, dishwasher_game, sample_configuration
from study.domains.space_fortress import figure_11_game, space_fortress_game
from study.domains.space_fortress import sample_configuration as sample_space_fortress
from study.interaction import interact
from study.robots.pragped import pragped
from study.robots.registry import HUMANS, ROBOTS, make_human, make_robot
from tests import naive

PB, WAIT = 1, 2


@functools.cache
def _optimum(game, theta):
    return naive.optimum(game, theta)


def _games():
    preset = PRESETS["paper"]
    config = sample_configuration(np.random.default_rng(4), preset, (1, 2, 1))
    yield "decluttering", declutter_game(config, preset=preset), config.true_hypothesis
    yield "dishwasher", dishwasher_game(), 0
    config = sample_space_fortress(np.random.default_rng(4))
    yield "space fortress", space_fortress_game(config), config.true_hypothesis


@pytest.mark.parametrize(
    ("domain", "game", "theta"), list(_games()), ids=lambda v: v if isinstance(v, str) else ""
)
@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
@pytest.mark.parametrize("human_name", sorted(HUMANS))
@pytest.mark.parametrize("beta", [float("inf"), 1.0])
def test_every_robot_plays_every_human_on_every_domain(domain, game, theta, robot_name, human_name, beta):
    robot = make_robot(robot_name, game, seed=1)
    shared = {"solution": robot.solution} if human_name == "pedagogic" and robot_name == "pragped" else {}
    human = make_human(human_name, game, theta, beta=beta, **shared)
    result = interact(game, theta, robot, human, rounds=2, rng=np.random.default_rng(2))
    human_state = human.start_round(human.initial_state())
    for played in result.rounds:
        total, s = 0.0, game.initial_state
        for k, record in enumerate(played.steps):
            step = record.step
            assert step.state == s
            assert game.available_joint[step.state, step.robot_action, step.human_action]
            assert game.T[step.state, step.robot_action, step.human_action, step.next_state] > 0
            # The robot plays a best action by its own scores; the human an action its policy allows.
            assert step.robot_action in tied_best(record.decision.scores)
            assert human.policy(human_state, s)[step.human_action] > 0
            human_state = human.observe(human_state, step)
            total += naive.composite(game, theta, s, step.robot_action, step.human_action, step.next_state)
            s = step.next_state
            assert k < game.horizon
        assert played.team_return == pytest.approx(total, abs=1e-9)
        assert played.ended == bool(game.terminal[s])
        human_state = human.start_round(human_state)
    best = _optimum(game, theta)
    assert result.optimum == pytest.approx(best, abs=1e-9)
    expected = [naive.fraction_of_optimal(r.team_return, best, game.metric_offset) for r in result.rounds]
    assert np.allclose(result.fractions, expected, atol=1e-12)


@pytest.mark.parametrize("model", ["conditioned", "marginal"])
def test_figure_11_prag_ped_waits_under_either_reading_of_its_human_model(model):
    # Paper, Figure 11: "the BaL and Prag-Ped robot goes straight for acting as bait". Prag-Ped does
    # not, and not because of how it reads the human (it waits under both readings, scores below):
    # it plans with the human's reward of each hypothesis, and under either one a human left the
    # choice takes the role it prefers, so leaving it the choice is worth more than taking a role.
    game = figure_11_game()
    robot = pragped(game, pedagogic_model=model)
    decision = robot.decide(robot.start_round(robot.initial_state()), game.initial_state)
    assert decision.action == WAIT
    expected = {"conditioned": (13.54, 20.25), "marginal": (13.30, 19.89)}[model]
    assert (round(decision.scores[PB], 2), round(decision.scores[WAIT], 2)) == expected
    node = robot.solution.node(0, game.initial_state, np.array([0.5, 0.5]))
    # Under the bait-lover hypothesis, the human the robot models positions to bait after a wait.
    assert int(np.argmax(node.policy[0, WAIT])) == PB
