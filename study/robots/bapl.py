"""BaPL, the Bayesian Planning Learner: BaL's learner, acting on a plan in belief space.

The paper names BaISL's myopia as its main limitation (section 7): its information gain "can only
reason about the next state, without a more long-term plan". BaPL keeps BaL's belief and its
update (Algorithm 1 with the optimistic human) and replaces the action rule: it scores each robot
action by its value over the rest of the round *and* the rounds after, given that its belief will
move with what the human does (``study.belief_planning``). The value of learning is the part of
that score which the same plan without belief updates lacks; no information weight is added.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from study.belief_planning import BeliefSpacePlanner
from study.birl import check_beta, check_lambda, predicted_policy
from study.choice import tied_best
from study.game import ICPLGame
from study.robots.base import Decision, RoundClock, check_decision_point, tie_break_rng
from study.robots.bayesian import BeliefState, OnlineBIRL

DEFAULT_LOOKAHEAD = 3
"""Levels of the belief search by default: the deepest whose 99th-percentile decision time on the
study layout stays under half the 20 ms budget (``benchmarks/robot_speed.py``). At least 2 are
needed for the robot's action to shape what it learns: the human's action at the root does not
depend on the robot's simultaneous one."""


@dataclass(frozen=True, eq=False)
class BayesianPlanningLearner(OnlineBIRL):
    """BaPL: online BIRL (Algorithm 1) and Bayes-adaptive planning over the rest of the interaction.

    Args:
        game: the ICPL game; its ``R_human`` spans ``Θ^h``.
        lam: ``λ`` of Algorithm 1, in ``(0.5, 1]`` (paper: 0.9).
        beta: the robot's model of the human's rationality ``β`` (paper: 1; authors' code: 5).
        lookahead: levels of the belief search (at least 1).
        rounds: rounds in the interaction, so that the rounds after the current one are valued;
            ``None`` values only the current round.
        learning_starts_round: rounds before this one do not update beliefs (authors' code: 1).
        plan_learning: ``False`` is the ablation that plans with the belief held (its learning
            value is 0); the robot still updates its belief when it observes.
        seed: seeds the tie-breaking among equally scored actions.
        name: how the robot is labelled in results.
    """

    game: ICPLGame
    lam: float = 0.9
    beta: float = 1.0
    lookahead: int = DEFAULT_LOOKAHEAD
    rounds: int | None = None
    learning_starts_round: int = 0
    plan_learning: bool = True
    seed: int = 0
    name: str = "BaPL"

    def __post_init__(self) -> None:
        check_lambda(self.lam)
        check_beta(self.beta, allow_infinite=False)
        if self.rounds is not None and (isinstance(self.rounds, bool) or self.rounds < 1):
            raise ValueError(f"rounds must be None or at least 1, got {self.rounds!r}")
        if self.learning_starts_round < 0:
            raise ValueError(f"learning_starts_round must be non-negative, got {self.learning_starts_round}")
        if self.seed < 0:
            raise ValueError(f"seed must be non-negative, got {self.seed}")
        _ = self.planner  # built (and its lookahead checked) once here

    @cached_property
    def planner(self) -> BeliefSpacePlanner:
        """The belief-space search; it keeps the Eq. 5 solutions of the beliefs it has met."""
        return BeliefSpacePlanner(self.game, self.lam, self.beta, self.lookahead)

    def rounds_after(self, clock: RoundClock) -> int:
        """How many rounds follow the current one (0 when ``rounds`` is not known)."""
        return 0 if self.rounds is None else max(0, self.rounds - 1 - clock.round_index)

    def decide(self, state: BeliefState, s: int) -> Decision:
        """Choose the action with the best value in belief space.

        The decision's ``scores`` are those values (this round and the rounds after);
        ``learning_value`` is the part of each that comes from what the robot expects to learn.
        """
        game = self.game
        clock = state.clock
        check_decision_point(game, clock, s)
        values = self.planner.root_values(
            clock.step_index,
            s,
            state.log_belief,
            rounds_after=self.rounds_after(clock),
            learn=self.plan_learning and clock.round_index >= self.learning_starts_round,
        )
        available = game.available_robot[s]
        best = tied_best(np.where(available, values.scores, -np.inf))
        action = int(best[0] if best.size == 1 else tie_break_rng(self.seed, clock).choice(best))
        belief = state.belief
        per_hypothesis = predicted_policy(self.potential[:, s, :], game.available_human[s], self.beta)
        return Decision(
            action=action,
            scores=values.scores,
            belief=belief,
            predicted_human=belief @ per_hypothesis,
            learning_value=values.learning,
        )


def bapl(
    game: ICPLGame,
    *,
    lam: float = 0.9,
    beta: float = 1.0,
    lookahead: int = DEFAULT_LOOKAHEAD,
    rounds: int | None = None,
    learning_starts_round: int = 0,
    plan_learning: bool = True,
    seed: int = 0,
) -> BayesianPlanningLearner:
    """The Bayesian Planning Learner (``docs/science.md``, "BaPL")."""
    if not isinstance(plan_learning, bool):
        raise ValueError(f"plan_learning must be true or false, got {plan_learning!r}")
    return BayesianPlanningLearner(
        game, lam, beta, lookahead, rounds, learning_starts_round, plan_learning, seed, "BaPL"
    )
