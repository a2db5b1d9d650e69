"""The scripted partners of the training tasks, in the shape of ``study.robots.base.Robot``.

They are not learners: ``idle`` always chooses No-Op, ``joins-heavy`` always reaches for the
first heavy object left (so a participant who chooses it too makes a joint lift).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from study.game import ICPLGame
from study.robots.base import Decision, RoundClock, Step


@dataclass(frozen=True, eq=False)
class ScriptedPartner:
    """A partner whose action depends only on the state."""

    game: ICPLGame
    mode: str
    name: str = "scripted"

    def initial_state(self) -> RoundClock:
        """The clock before the first round."""
        return RoundClock()

    def start_round(self, state: RoundClock) -> RoundClock:
        """The clock at the start of the next round."""
        return state.next_round()

    def observe(self, state: RoundClock, step: Step) -> RoundClock:
        """The clock after one more step."""
        return state.next_step()

    def decide(self, state: RoundClock, s: int) -> Decision:
        """No-Op (``idle``), or the first available heavy type (``joins-heavy``)."""
        game = self.game
        noop = game.robot_noop if game.robot_noop is not None else game.n_robot_actions - 1
        action = noop
        if self.mode == "joins-heavy":
            types = game.metadata["types"]
            assert isinstance(types, tuple)
            heavy = [k for k, kind in enumerate(types) if kind.heavy and game.available_robot[s, k]]
            action = heavy[0] if heavy else noop
        scores = np.where(game.available_robot[s], 0.0, -np.inf)
        scores[action] = 1.0
        return Decision(action=action, scores=scores)
