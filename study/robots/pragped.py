"""The Prag-Ped baseline robot: pragmatic action on the pragmatic-pedagogic solution (§9.3.2 item 3).

The robot assumes a pedagogic human (``study.pedagogy``): it acts by the solution's best response
``π_r*(s, b)`` and updates its belief with the pedagogic likelihood
``b'(θ) ∝ π_h(a_h | s, b, a_r, θ) b(θ)``, using the robot action it actually took. Under the
``"marginal"`` reading of ``pedagogic_model`` that likelihood does not depend on ``a_r``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from study.choice import tied_best
from study.game import ICPLGame
from study.pedagogy import DEFAULT_LOOKAHEAD, PragPedSolution
from study.robots.base import Decision, RoundClock, Step, tie_break_rng
from study.robots.bayesian import BeliefState


@dataclass(frozen=True, eq=False)
class PragPedRobot:
    """The pragmatic robot of Fisac et al. (2017) as the paper's baseline.

    Args:
        game: the ICPL game.
        beta: the ``β`` of the pedagogic human it assumes (paper: 1).
        lookahead: levels of the solution's tree in which beliefs change (``None``: exact).
        seed: seeds the tie-breaking among equally scored actions.
        pedagogic_model: how it reads the human, ``"conditioned"`` on its own move (the default)
            or ``"marginal"`` over it (``study.pedagogy``).
    """

    game: ICPLGame
    beta: float = 1.0
    lookahead: int | None = DEFAULT_LOOKAHEAD
    seed: int = 0
    name: str = "Prag-Ped"
    solution: PragPedSolution | None = field(default=None, repr=False)
    pedagogic_model: str = "conditioned"

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ValueError(f"seed must be non-negative, got {self.seed}")
        if self.solution is None:
            solution = PragPedSolution(self.game, self.beta, self.lookahead, self.pedagogic_model)
            object.__setattr__(self, "solution", solution)
        elif (
            self.solution.game,
            self.solution.beta,
            self.solution.lookahead,
            self.solution.pedagogic_model,
        ) != (self.game, self.beta, self.lookahead, self.pedagogic_model):
            raise ValueError("the given solution was built for another game, beta, lookahead or model")

    @property
    def _solution(self) -> PragPedSolution:
        assert self.solution is not None
        return self.solution

    def initial_state(self) -> BeliefState:
        """A uniform prior over ``Θ^h`` before the first round."""
        n = self.game.n_hypotheses
        return BeliefState(np.full(n, -np.log(n)), RoundClock())

    def start_round(self, state: BeliefState) -> BeliefState:
        """Beliefs carry over from round to round."""
        return BeliefState(state.log_belief, state.clock.next_round())

    def decide(self, state: BeliefState, s: int) -> Decision:
        """``π_r*(s, b)``: the action with the best belief-expected pedagogic Q."""
        clock = state.clock
        if clock.round_index < 0:
            raise ValueError("start_round must be called before decide")
        node = self._solution.node(clock.step_index, s, state.belief)
        best = tied_best(node.robot_scores)
        action = int(best[0] if best.size == 1 else tie_break_rng(self.seed, clock).choice(best))
        return Decision(
            action=action,
            scores=node.robot_scores,
            belief=state.belief,
            predicted_human=state.belief @ node.policy[:, action, :],
        )

    def observe(self, state: BeliefState, step: Step) -> BeliefState:
        """Update the belief with the pedagogic likelihood of the observed joint action."""
        log_belief = self._solution.update_log_belief(
            state.log_belief, state.clock.step_index, step.state, step.robot_action, step.human_action
        )
        return BeliefState(log_belief, state.clock.next_step())


def pragped(
    game: ICPLGame,
    *,
    beta: float = 1.0,
    lookahead: int | None = DEFAULT_LOOKAHEAD,
    seed: int = 0,
    solution: PragPedSolution | None = None,
    pedagogic_model: str = "conditioned",
) -> PragPedRobot:
    """The Prag-Ped robot; pass the pedagogic human's ``solution`` to share its cache."""
    return PragPedRobot(game, beta, lookahead, seed, "Prag-Ped", solution, pedagogic_model)
