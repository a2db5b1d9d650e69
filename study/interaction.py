"""Rounds of play between a robot and a simulated human (Algorithms 3 and 4, outer loop).

An interaction is ``N`` rounds; each starts from the game's initial state and the robot's belief
carries over from round to round. Performance is the fraction of the full-information optimum
achieved per round (section 5); see ``fraction_of_optimal`` for negative returns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from study.game import ICPLGame
from study.humans import Human
from study.planning import optimal_return
from study.robots.base import Decision, Robot, Step


@dataclass(frozen=True, eq=False)
class StepRecord:
    """One step of a round with its reward under the true hypothesis and the robot's decision."""

    step: Step
    reward: float
    decision: Decision


@dataclass(frozen=True, eq=False)
class RoundResult:
    """The steps of one round, its undiscounted composite return and whether it reached its end.

    ``ended`` is false for a round cut at the game's ``horizon`` in a state that is not terminal
    (a *stalled* round: the team never finished the task).
    """

    steps: tuple[StepRecord, ...]
    team_return: float
    ended: bool


@dataclass(frozen=True, eq=False)
class InteractionResult:
    """All rounds of one robot-human interaction and the full-information optimum of a round."""

    rounds: tuple[RoundResult, ...]
    optimum: float
    metric_offset: float = 0.0

    @property
    def returns(self) -> np.ndarray:
        """The team return of every round."""
        return np.array([r.team_return for r in self.rounds])

    @property
    def fractions(self) -> np.ndarray:
        """The fraction of optimal of every round."""
        return np.array(
            [fraction_of_optimal(r.team_return, self.optimum, offset=self.metric_offset) for r in self.rounds]
        )


def fraction_of_optimal(team_return: float, optimum: float, *, offset: float = 0.0) -> float:
    """``max(0, R + c) / (R* + c)``: the paper's metric, negative returns counted as 0.

    ``c`` is the game's ``metric_offset`` (0 for decluttering). The shifted optimum must be
    positive for the ratio to mean anything; ``ValueError`` otherwise.
    """
    if not optimum + offset > 0:
        raise ValueError(
            f"the optimum (+ offset {offset}) must be positive to take a fraction of it, got {optimum}"
        )
    return max(0.0, team_return + offset) / (optimum + offset)


def fraction_of_baseline_gap(team_return: float, optimum: float, baseline: float) -> float:
    """``(R - B) / (R* - B)``: how much of the gap from a baseline's return ``B`` to the optimum is closed.

    ``B`` is the return of a baseline robot (the one that always waits) with the same human in the
    same round; 0 means "no better than the baseline", 1 "optimal", and a negative value a team
    worse than the baseline (not clipped, unlike ``fraction_of_optimal``). No offset is needed. The
    optimum must exceed the baseline; ``ValueError`` otherwise.
    """
    if not optimum > baseline:
        raise ValueError(f"the optimum {optimum} must exceed the baseline's return {baseline}")
    return (team_return - baseline) / (optimum - baseline)


def play_round(
    game: ICPLGame,
    theta: int,
    robot: Robot[Any],
    robot_state: Any,
    human: Human[Any],
    human_state: Any,
    rng: np.random.Generator,
) -> tuple[RoundResult, Any, Any]:
    """Play one round from the initial state; return it and both agents' states after it."""
    robot_state = robot.start_round(robot_state)
    human_state = human.start_round(human_state)
    reward = game.composite_reward(theta)
    s = game.initial_state
    records: list[StepRecord] = []
    for _ in range(game.horizon):
        if game.terminal[s]:
            break
        decision = robot.decide(robot_state, s)
        a_h = int(rng.choice(game.n_human_actions, p=human.policy(human_state, s)))
        a_r = decision.action
        s_next = int(rng.choice(game.n_states, p=game.T[s, a_r, a_h]))
        step = Step(s, a_r, a_h, s_next)
        records.append(StepRecord(step, float(reward[s, a_r, a_h, s_next]), decision))
        robot_state = robot.observe(robot_state, step)
        human_state = human.observe(human_state, step)
        s = s_next
    result = RoundResult(tuple(records), float(sum(r.reward for r in records)), bool(game.terminal[s]))
    return result, robot_state, human_state


def interact(
    game: ICPLGame,
    theta: int,
    robot: Robot[Any],
    human: Human[Any],
    *,
    rounds: int,
    rng: np.random.Generator,
) -> InteractionResult:
    """Play ``rounds`` rounds, the robot's beliefs carried from each round to the next."""
    if rounds < 1:
        raise ValueError(f"rounds must be at least 1, got {rounds}")
    robot_state = robot.initial_state()
    human_state = human.initial_state()
    results = []
    for _ in range(rounds):
        result, robot_state, human_state = play_round(
            game, theta, robot, robot_state, human, human_state, rng
        )
        results.append(result)
    return InteractionResult(tuple(results), optimal_return(game, theta), game.metric_offset)
