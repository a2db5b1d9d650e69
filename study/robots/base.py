"""The one small interface every robot partner implements, for simulations and the server alike.

A robot is an immutable policy object plus an immutable *state* value that the caller threads
through: ``initial_state()`` before any round, ``start_round(state)`` at the start of every round,
``decide(state, s)`` for an action and its explanation, and ``observe(state, step)`` after the
joint step. The same steps replayed from ``initial_state()`` rebuild the same state, and a
decision depends only on the robot's settings, its seed and that state, so a server can persist
a robot as its seed plus the steps it observed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np

from study.choice import tied_best
from study.game import FloatArray, ICPLGame


@dataclass(frozen=True)
class Step:
    """One observed joint step ``(s, a_r, a_h, s')``."""

    state: int
    robot_action: int
    human_action: int
    next_state: int


@dataclass(frozen=True, eq=False)
class Decision:
    """The robot's choice in a state, with what it was based on.

    Attributes:
        action: the chosen robot action ``a_r``.
        scores: the score of every robot action (``-inf`` where unavailable), e.g. Eq. 4 or 8.
        belief: ``b(θ)`` over the hypotheses when the robot keeps one, else ``None``.
        predicted_human: the predicted human policy ``π̂_h(a_h | s)`` when the robot has one.
        information_gain: ``I(b, s, a_r)`` per robot action (BaISL only).
        alpha: the information switch α of Eq. 9 (BaISL only).
        learning_value: the part of each action's score that is the value of what the robot
            expects to learn by it, in the scores' units (BaPL only).
        reward_scores: the scores before the information-gain boost, Eq. 4 for BaISL (robots
            with such a boost only); the action *departs* from them when it is not among their
            tied best (``departs``).
    """

    action: int
    scores: FloatArray
    belief: FloatArray | None = None
    predicted_human: FloatArray | None = None
    information_gain: FloatArray | None = None
    alpha: float | None = None
    learning_value: FloatArray | None = None
    reward_scores: FloatArray | None = None

    @property
    def departs(self) -> bool | None:
        """Whether the boost changed the choice: the action is not a best of ``reward_scores``.

        ``None`` for a robot without a boost. For BaISL this says whether BaL, holding the same
        belief (the two update it alike), would have chosen differently here.
        """
        if self.reward_scores is None:
            return None
        return bool(self.action not in tied_best(self.reward_scores))


@dataclass(frozen=True)
class RoundClock:
    """Where a robot is in an interaction: round (0-based, -1 before the first) and step."""

    round_index: int = -1
    step_index: int = 0

    def next_round(self) -> RoundClock:
        """The clock at the start of the next round."""
        return RoundClock(self.round_index + 1, 0)

    def next_step(self) -> RoundClock:
        """The clock after one more step of this round."""
        return RoundClock(self.round_index, self.step_index + 1)


def check_decision_point(game: ICPLGame, clock: RoundClock, s: int) -> None:
    """``ValueError`` unless ``s`` is a state of ``game`` and ``clock`` is at a step of a started round."""
    game.check_state(s)
    if clock.round_index < 0:
        raise ValueError("start_round must be called before decide")
    if not 0 <= clock.step_index < game.horizon:
        raise ValueError(f"step {clock.step_index} is past the round's horizon of {game.horizon} steps")


StateT = TypeVar("StateT")


class Robot(Protocol[StateT]):
    """A robot partner in an ICPL game."""

    @property
    def name(self) -> str:
        """How the robot is labelled in results."""
        ...

    def initial_state(self) -> StateT:
        """The state before the first round."""
        ...

    def start_round(self, state: StateT) -> StateT:
        """The state at the start of the next round (beliefs carry over)."""
        ...

    def decide(self, state: StateT, s: int) -> Decision:
        """Choose an action in game state ``s``."""
        ...

    def observe(self, state: StateT, step: Step) -> StateT:
        """The state after observing the joint step ``step``."""
        ...


def tie_break_rng(seed: int, clock: RoundClock) -> np.random.Generator:
    """A generator for breaking ties that depends only on the seed and the clock."""
    return np.random.default_rng((seed, clock.round_index, clock.step_index))
