"""The abstraction test of issue 3: every robot and every simulated human runs, unchanged, on every domain."""

import numpy as np
import pytest

from study.domains.decluttering import PRESETS, declutter_game, dishwasher_game, sample_configuration
from study.domains.space_fortress import figure_11_game, space_fortress_game
from study.domains.space_fortress import sample_configuration as sample_space_fortress
from study.humans import pedagogic_human
from study.interaction import interact
from study.pedagogy import PragPedSolution
from study.robots.pragped import pragped
from study.robots.registry import HUMANS, ROBOTS, make_human, make_robot

PB, WAIT = 1, 2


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
    assert np.all((result.fractions >= 0) & (result.fractions <= 1))
    for round_result in result.rounds:
        assert 1 <= len(round_result.steps) <= game.horizon
        for record in round_result.steps:
            step = record.step
            assert game.available_joint[step.state, step.robot_action, step.human_action]
            assert game.T[step.state, step.robot_action, step.human_action, step.next_state] > 0
            if record.decision.belief is not None:
                assert record.decision.belief.sum() == pytest.approx(1.0)


@pytest.mark.xfail(
    strict=True,
    reason="paper Figure 11: Prag-Ped goes straight for the bait role; here it waits (scores: wait 20.25, "
    "position to bait 13.54), because its human model sees the robot's move and then takes the bait role",
)
def test_figure_11_paper_claim_prag_ped_goes_straight_for_the_bait_role():
    game = figure_11_game()
    robot = pragped(game)
    assert robot.decide(robot.start_round(robot.initial_state()), game.initial_state).action == PB


def test_figure_11_prag_ped_expects_the_human_to_take_the_bait_role_when_it_waits():
    game = figure_11_game()
    node = PragPedSolution(game).node(0, game.initial_state, np.array([0.5, 0.5]))
    # Under the bait-lover hypothesis, the pedagogic human who sees the robot wait positions to bait.
    assert int(np.argmax(node.policy[0, WAIT])) == PB
    assert node.robot_scores[WAIT] > node.robot_scores[PB]
    human = pedagogic_human(game, 0)
    assert human.policy(human.start_round(human.initial_state()), game.initial_state).sum() == pytest.approx(
        1.0
    )
