"""A robot that always waits: the floor a learning robot has to beat.

It chooses No-Op in every state and learns nothing. In Team Space Fortress it leaves the whole task
to the human, who cannot finish it alone (an agent completes at most three of the four task
actions), so every round it plays runs to the step limit; its % of optimal there shows how much of
the +100 metric offset a team earns by doing nothing (``docs/experiments.md``). It is also the
baseline of the ``baseline`` metric (``study.interaction.fraction_of_baseline_gap``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from study.game import ICPLGame
from study.robots.base import Decision, RoundClock, Step, check_decision_point


@dataclass(frozen=True, eq=False)
class AlwaysWait:
    """The robot that chooses the game's robot No-Op in every state.

    Args:
        game: the ICPL game; it must name a ``robot_noop``.
        seed: accepted for the common robot interface; nothing here is random.
        name: how the robot is labelled in results.
    """

    game: ICPLGame
    seed: int = 0
    name: str = "Always wait"

    def __post_init__(self) -> None:
        noop = self.game.robot_noop
        if noop is None or not self.game.available_robot[:, noop].all():
            raise ValueError(f"game {self.game.name!r} has no always-available robot No-Op to wait with")
        if self.seed < 0:
            raise ValueError(f"seed must be non-negative, got {self.seed}")

    def initial_state(self) -> RoundClock:
        """The clock before the first round."""
        return RoundClock()

    def start_round(self, state: RoundClock) -> RoundClock:
        """The clock at the start of the next round."""
        return state.next_round()

    def decide(self, state: RoundClock, s: int) -> Decision:
        """No-Op, scored 0 against ``-inf`` for every other action."""
        check_decision_point(self.game, state, s)
        noop = self.game.robot_noop
        assert noop is not None
        scores = np.full(self.game.n_robot_actions, -np.inf)
        scores[noop] = 0.0
        return Decision(action=noop, scores=scores)

    def observe(self, state: RoundClock, step: Step) -> RoundClock:
        """The clock one step later."""
        return state.next_step()


def always_wait(game: ICPLGame, *, seed: int = 0) -> AlwaysWait:
    """The robot that always waits."""
    return AlwaysWait(game, seed, "Always wait")
