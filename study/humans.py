"""Simulated human partners (appendix 9.3.1).

Each knows the true hypothesis ``θ^h`` and chooses by a Boltzmann rule with temperature ``β``
(``β = inf``: rational, uniform over tied best actions). Humans share the robots' shape: an
immutable policy object and a state value threaded through ``start_round`` and ``observe``, so a
human that models the robot's belief (the pedagogic human of Prag-Ped) fits the same loop.

``may_noop=False`` is the authors' variant in which simulated humans never choose No-Op (unless
it is the only available action).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, TypeVar

import numpy as np

from study.birl import best_case_reward, check_beta
from study.choice import boltzmann
from study.game import BoolArray, FloatArray, ICPLGame
from study.pedagogy import DEFAULT_LOOKAHEAD, PragPedSolution
from study.robots.base import RoundClock, Step
from study.robots.bayesian import BeliefState

StateT = TypeVar("StateT")


class Human(Protocol[StateT]):
    """A simulated human partner."""

    @property
    def name(self) -> str:
        """How the human model is labelled in results."""
        ...

    def initial_state(self) -> StateT:
        """The state before the first round."""
        ...

    def start_round(self, state: StateT) -> StateT:
        """The state at the start of the next round."""
        ...

    def policy(self, state: StateT, s: int) -> FloatArray:
        """``π_h(a_h | s)`` as a distribution over the human's actions."""
        ...

    def observe(self, state: StateT, step: Step) -> StateT:
        """The state after the joint step ``step``."""
        ...


def human_choices(game: ICPLGame, *, may_noop: bool) -> BoolArray:
    """``[s, a_h]``: the actions a simulated human considers (No-Op only when nothing else is left)."""
    available = game.available_human.copy()
    noop = game.human_noop
    if not may_noop and noop is not None:
        others = available.copy()
        others[:, noop] = False
        available[:, noop] &= ~others.any(axis=1)
    return available


@dataclass(frozen=True, eq=False)
class _MyopicHuman:
    """A human whose choice depends only on the state: ``π_h(a_h|s) ∝ exp(β · value[s, a_h])``."""

    game: ICPLGame
    theta: int
    beta: float = float("inf")
    may_noop: bool = True
    name: str = "human"

    def __post_init__(self) -> None:
        check_beta(self.beta, allow_infinite=True)
        if not 0 <= self.theta < self.game.n_hypotheses:
            raise ValueError(f"theta {self.theta} is not a hypothesis index in [0, {self.game.n_hypotheses})")

    def action_values(self) -> FloatArray:
        """``value[s, a_h]`` the human maximises."""
        raise NotImplementedError

    @cached_property
    def _available(self) -> BoolArray:
        return human_choices(self.game, may_noop=self.may_noop)

    @cached_property
    def _policy(self) -> FloatArray:
        return boltzmann(self.action_values(), self._available, self.beta)

    def initial_state(self) -> RoundClock:
        """The clock before the first round (this human keeps no other state)."""
        return RoundClock()

    def start_round(self, state: RoundClock) -> RoundClock:
        """Advance the clock to the next round."""
        return state.next_round()

    def policy(self, state: RoundClock, s: int) -> FloatArray:
        """``π_h(a_h | s)``."""
        self.game.check_state(s)
        return np.asarray(self._policy[s])

    def observe(self, state: RoundClock, step: Step) -> RoundClock:
        """Advance the clock by one step."""
        return state.next_step()


class OptimisticHuman(_MyopicHuman):
    """The optimistic-reward human (§9.3.1, item 1): the model BaL and BaISL assume.

    ``π_h(a_h|s) ∝ exp(β max_{a_r} Σ_s' T(s'|s, a_r, a_h) R_θ(s, a_r, a_h, s'))``: it expects the
    robot's best complementary action (the best-case reward of Eq. 2 under the true ``θ^h``).
    """

    def action_values(self) -> FloatArray:
        """The best-case reward ``r_bc(s, a_h | θ^h)``."""
        return np.asarray(best_case_reward(self.game)[self.theta])


class ExpectedRewardHuman(_MyopicHuman):
    """The expected-reward human (§9.3.1, item 2): a model none of the robots assume.

    ``π_h(a_h|s) ∝ exp(β · mean_{a_r} Σ_s' T(s'|s, a_r, a_h) R_θ(s, a_r, a_h, s'))``: the robot's
    action is marginalised under a uniform distribution over the robot actions available in ``s``
    (No-Op included). The paper's formula prints a sum, which for a fixed ``s`` differs from the
    mean only by the factor ``|A^r(s)|`` and so only rescales ``β``; we use the mean so that
    ``β`` means the same for every human model.
    """

    def action_values(self) -> FloatArray:
        """The expected reward under a uniform robot action."""
        weights = self.game.available_robot / self.game.available_robot.sum(axis=1, keepdims=True)
        return np.asarray(np.einsum("sa,sab->sb", weights, self.game.expected_composite_reward[self.theta]))


@dataclass(frozen=True, eq=False)
class PedagogicHuman:
    """The pedagogic human (§9.3.1 item 3): the human side of the pragmatic-pedagogic solution.

    It tracks the belief a Prag-Ped robot would hold (updated with the pedagogic likelihood, as
    ``study.robots.pragped`` does) and, since it cannot see the robot's simultaneous move, scores
    each of its actions by the pedagogic ``Q(s, b, a_h, a_r; θ^h)`` averaged over the robot actions
    available in ``s`` (the paper sums them, which only rescales ``β``), then chooses by ``β``.

    Args:
        game: the ICPL game.
        theta: the true hypothesis.
        beta: the human's own rationality (``inf``: rational).
        may_noop: whether it may choose No-Op while other actions remain.
        solution: the pragmatic-pedagogic solution it reasons with; its ``β`` is the one of the
            robot's model of the human (share the robot's solution to share its cache).
    """

    game: ICPLGame
    theta: int
    beta: float
    may_noop: bool
    solution: PragPedSolution
    name: str = "pedagogic"

    def __post_init__(self) -> None:
        check_beta(self.beta, allow_infinite=True)
        if not 0 <= self.theta < self.game.n_hypotheses:
            raise ValueError(f"theta {self.theta} is not a hypothesis index in [0, {self.game.n_hypotheses})")
        if self.solution.game is not self.game:
            raise ValueError("the pragmatic-pedagogic solution belongs to another game")

    @cached_property
    def _available(self) -> BoolArray:
        return human_choices(self.game, may_noop=self.may_noop)

    def initial_state(self) -> BeliefState:
        """A uniform model of the robot's belief before the first round."""
        n = self.game.n_hypotheses
        return BeliefState(np.full(n, -np.log(n)), RoundClock())

    def start_round(self, state: BeliefState) -> BeliefState:
        """The modelled belief carries over, as the robot's does."""
        return BeliefState(state.log_belief, state.clock.next_round())

    def policy(self, state: BeliefState, s: int) -> FloatArray:
        """``π_h(a_h | s, b) ∝ exp(β · mean_{a_r} Q(s, b, a_h, a_r; θ^h))``."""
        node = self.solution.node(state.clock.step_index, s, state.belief)
        robot_actions = self.game.available_robot[s]
        values = node.Q[self.theta][robot_actions].mean(axis=0)
        return boltzmann(values, self._available[s], self.beta)

    def observe(self, state: BeliefState, step: Step) -> BeliefState:
        """Update the modelled belief as the Prag-Ped robot would."""
        log_belief = self.solution.update_log_belief(
            state.log_belief, state.clock.step_index, step.state, step.robot_action, step.human_action
        )
        return BeliefState(log_belief, state.clock.next_step())


def optimistic_human(
    game: ICPLGame, theta: int, *, beta: float = float("inf"), may_noop: bool = True
) -> OptimisticHuman:
    """An optimistic-reward human with the true hypothesis ``theta``."""
    return OptimisticHuman(game, theta, beta, may_noop, "optimistic")


def expected_reward_human(
    game: ICPLGame, theta: int, *, beta: float = float("inf"), may_noop: bool = True
) -> ExpectedRewardHuman:
    """An expected-reward human with the true hypothesis ``theta``."""
    return ExpectedRewardHuman(game, theta, beta, may_noop, "expected")


def pedagogic_human(
    game: ICPLGame,
    theta: int,
    *,
    beta: float = float("inf"),
    may_noop: bool = True,
    model_beta: float = 1.0,
    lookahead: int | None = DEFAULT_LOOKAHEAD,
    solution: PragPedSolution | None = None,
    pedagogic_model: str = "conditioned",
) -> PedagogicHuman:
    """A pedagogic human; ``model_beta``, ``lookahead`` and ``pedagogic_model`` define its solution.

    They are ignored when a ``solution`` is given (share the Prag-Ped robot's).
    """
    if solution is None:
        solution = PragPedSolution(game, model_beta, lookahead, pedagogic_model)
    return PedagogicHuman(game, theta, beta, may_noop, solution, "pedagogic")
