"""BaL and BaISL: online BIRL with an optimistic human model, planning under beliefs (section 4).

Each step the robot (1) has updated its belief with the human's last action by Algorithm 1,
(2) plans under the belief-expected reward by backward induction (Eq. 5, Algorithm 5), and
(3) acts by Eq. 4 (BaL) or, adding the information-gain boost ``w · α · I(b, s, a_r)``, by Eq. 8
(BaISL, Algorithm 2). The weight ``w`` is not in the paper (its Eq. 8 adds ``α I`` as is); the
authors' code uses 10, and with normalised entropy a weight of 1 can rarely outweigh a reward gap
(see ``docs/science.md``). Since ``Σ_{a_h} π̂_h(a_h|s) = 1``, the ``α I`` term of Eq. 8 is added once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from study.birl import check_beta, check_lambda, potentials, predicted_policy, update_log_belief
from study.choice import tied_best
from study.game import FloatArray, ICPLGame
from study.information import information_gain, information_switch
from study.planning import backward_induction, belief_expected_reward
from study.robots.base import Decision, RoundClock, Step, check_decision_point, tie_break_rng


@dataclass(frozen=True, eq=False)
class BeliefState:
    """A Bayesian learner's state: ``log b(θ)`` and where it is in the interaction."""

    log_belief: FloatArray
    clock: RoundClock

    @property
    def belief(self) -> FloatArray:
        """``b(θ)`` as probabilities."""
        return np.asarray(np.exp(self.log_belief))


class OnlineBIRL:
    """The belief of an online BIRL learner and its update (Algorithm 1, optimistic human model).

    Shared by the learners that keep BaL's belief (BaL, BaISL, BaPL); a subclass gives ``game``,
    ``lam``, ``beta`` and ``learning_starts_round`` (rounds before it do not update beliefs).
    """

    game: ICPLGame
    lam: float
    beta: float
    learning_starts_round: int

    @cached_property
    def potential(self) -> FloatArray:
        """``r(s, a_h | θ)`` of Algorithm 1, line 3, as ``[θ, s, a_h]``."""
        return potentials(self.game, self.lam)

    def initial_state(self) -> BeliefState:
        """A uniform prior over ``Θ^h`` (Algorithm 3, line 1), before the first round."""
        n = self.game.n_hypotheses
        return BeliefState(np.full(n, -np.log(n)), RoundClock())

    def start_round(self, state: BeliefState) -> BeliefState:
        """Beliefs carry over from round to round."""
        return BeliefState(state.log_belief, state.clock.next_round())

    def observe(self, state: BeliefState, step: Step) -> BeliefState:
        """Update the belief with the human's action ``a_h`` in ``s`` (Algorithm 1)."""
        self.game.check_state(step.state)
        if state.clock.round_index < self.learning_starts_round:
            return BeliefState(state.log_belief, state.clock.next_step())
        log_belief = update_log_belief(
            state.log_belief, self.potential[:, step.state, step.human_action], self.beta
        )
        return BeliefState(log_belief, state.clock.next_step())


@dataclass(frozen=True, eq=False)
class BayesianLearner(OnlineBIRL):
    """BaL (``info_gain_weight == 0``) or BaISL (``info_gain_weight > 0``).

    Args:
        game: the ICPL game; its ``R_human`` spans the hypothesis space ``Θ^h``.
        lam: the rationality threshold ``λ`` of Algorithm 1, in ``(0.5, 1]`` (paper: 0.9).
        beta: the robot's model of the human's rationality ``β`` (paper: 1; authors' code: 5).
        info_gain_weight: ``w`` in front of ``α I`` (0 for BaL).
        learning_starts_round: rounds before this one do not update beliefs (authors' code: 1).
        seed: seeds the tie-breaking among equally scored actions.
        name: how the robot is labelled in results.
    """

    game: ICPLGame
    lam: float = 0.9
    beta: float = 1.0
    info_gain_weight: float = 0.0
    learning_starts_round: int = 0
    seed: int = 0
    name: str = "BaL"

    def __post_init__(self) -> None:
        check_lambda(self.lam)
        check_beta(self.beta, allow_infinite=False)
        if not (self.info_gain_weight >= 0 and np.isfinite(self.info_gain_weight)):
            raise ValueError(f"info_gain_weight must be finite and non-negative, got {self.info_gain_weight}")
        if self.learning_starts_round < 0:
            raise ValueError(f"learning_starts_round must be non-negative, got {self.learning_starts_round}")
        if self.seed < 0:
            raise ValueError(f"seed must be non-negative, got {self.seed}")
        _ = self.potential  # computed once here, so that no decision pays for it

    def decide(self, state: BeliefState, s: int) -> Decision:
        """Choose ``a_r`` by Eq. 4 (BaL) or Eq. 8 (BaISL) in state ``s``."""
        game = self.game
        clock = state.clock
        check_decision_point(game, clock, s)
        belief = state.belief
        Q = backward_induction(game, belief_expected_reward(game, belief), gamma=game.gamma)[
            clock.step_index, s
        ]
        per_hypothesis = predicted_policy(self.potential[:, s, :], game.available_human[s], self.beta)
        predicted = belief @ per_hypothesis
        available = game.available_robot[s]
        # Unavailable human actions have π̂_h = 0; keep their -inf Q out of the sum.
        scores = np.where(available, np.where(predicted > 0, Q, 0.0) @ predicted, -np.inf)
        gain: FloatArray | None = None
        alpha: float | None = None
        reward_scores: FloatArray | None = None
        if self.info_gain_weight > 0:
            gain = information_gain(game, s, state.log_belief, self.potential, predicted, self.beta)
            alpha = information_switch(state.log_belief, per_hypothesis)
            reward_scores = scores
            scores = scores + self.info_gain_weight * alpha * gain
        best = tied_best(np.where(available, scores, -np.inf))
        action = int(best[0] if best.size == 1 else tie_break_rng(self.seed, clock).choice(best))
        return Decision(
            action=action,
            scores=scores,
            belief=belief,
            predicted_human=predicted,
            information_gain=gain,
            alpha=alpha,
            reward_scores=reward_scores,
        )


def bal(
    game: ICPLGame,
    *,
    lam: float = 0.9,
    beta: float = 1.0,
    learning_starts_round: int = 0,
    seed: int = 0,
) -> BayesianLearner:
    """The Bayesian Learner (Algorithm 4): Eq. 4, no information-gain term."""
    return BayesianLearner(game, lam, beta, 0.0, learning_starts_round, seed, "BaL")


def baisl(
    game: ICPLGame,
    *,
    lam: float = 0.9,
    beta: float = 1.0,
    info_gain_weight: float = 10.0,
    learning_starts_round: int = 0,
    seed: int = 0,
) -> BayesianLearner:
    """The Bayesian Information Seeking Learner (Algorithm 3): Eq. 8."""
    if not info_gain_weight > 0:
        raise ValueError(f"BaISL needs a positive info_gain_weight, got {info_gain_weight}")
    return BayesianLearner(game, lam, beta, info_gain_weight, learning_starts_round, seed, "BaISL")
