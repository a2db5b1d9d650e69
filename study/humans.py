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
from study.robots.base import RoundClock, Step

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
        available = self.game.available_human.copy()
        noop = self.game.human_noop
        if not self.may_noop and noop is not None:
            others = available.copy()
            others[:, noop] = False
            available[:, noop] &= ~others.any(axis=1)
        return available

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
