"""Online Bayesian inverse RL with an optimistic human model (Algorithm 1, Eqs. 1-3, §9.2).

Arrays over the hypothesis space ``Θ^h`` use the axis order ``[θ, s, a_h]``. Beliefs are kept as
log-probabilities so that repeated updates never underflow.
"""

from __future__ import annotations

import numpy as np

from study.choice import TIE_TOLERANCE, boltzmann
from study.game import FloatArray, ICPLGame


def check_lambda(lam: float) -> None:
    """Raise ``ValueError`` unless ``λ`` lies in ``(0.5, 1]`` (a best action must be likelier)."""
    if not 0.5 < lam <= 1.0:
        raise ValueError(f"lambda must lie in (0.5, 1], got {lam}")


def check_beta(beta: float, *, allow_infinite: bool) -> None:
    """Raise ``ValueError`` unless ``β`` is positive (and finite unless ``allow_infinite``)."""
    if not beta > 0 or (not allow_infinite and not np.isfinite(beta)):
        kind = "positive" if allow_infinite else "positive and finite"
        raise ValueError(f"beta must be {kind}, got {beta}")


def best_case_reward(game: ICPLGame) -> FloatArray:
    """``r_bc(s, a_h | θ) = max_{a_r} Σ_s' T(s'|s, a_r, a_h) R_θ(s, a_r, a_h, s')`` (Eq. 2).

    The robot action sits inside both ``T`` and ``R``, and the maximum runs over the robot
    actions available in ``s``. Returns ``[θ, s, a_h]``; unavailable human actions are ``-inf``.
    """
    reward = np.where(game.available_robot[None, :, :, None], game.expected_composite_reward, -np.inf)
    r_bc = reward.max(axis=2)
    return np.where(game.available_human[None], r_bc, -np.inf)


def potentials(game: ICPLGame, lam: float) -> FloatArray:
    """The thresholded Boltzmann potential ``r(s, a_h | θ)`` of Algorithm 1, line 3.

    ``λ`` where ``a_h`` attains the best best-case reward among the human's available actions in
    ``s`` (within ``TIE_TOLERANCE``), ``1 - λ`` otherwise. Returns ``[θ, s, a_h]``; the value
    at unavailable actions is ``1 - λ`` and is never used for them.
    """
    check_lambda(lam)
    r_bc = best_case_reward(game)
    best = r_bc.max(axis=2, keepdims=True)
    return np.where(r_bc >= best - TIE_TOLERANCE, lam, 1.0 - lam)


def update_log_belief(log_belief: FloatArray, potential: FloatArray, beta: float) -> FloatArray:
    """One BIRL update ``b(θ) ∝ exp(β r(s_t, a_t^h | θ)) b_0(θ)`` (Algorithm 1, lines 4-6; Eq. 1).

    Args:
        log_belief: ``log b_0[θ]``, normalised (a leading batch axis is allowed).
        potential: ``r(s_t, a_t^h | θ)`` for the observed state and human action, as ``[θ]``.
        beta: the robot's model of the human's rationality ``β``.

    Returns:
        ``log b[θ]``, normalised. The normaliser ``Z_t`` of line 4 runs over hypotheses and
        cancels in the posterior.
    """
    unnormalised = log_belief + beta * potential
    return np.asarray(unnormalised - np.logaddexp.reduce(unnormalised, axis=-1, keepdims=True))


def predicted_policy(potential_s: FloatArray, available: np.ndarray, beta: float) -> FloatArray:
    """``π̂_h(a_h | s; θ) ∝ exp(β r(s, a_h | θ))`` over the available actions (Algorithm 1, line 8).

    Args:
        potential_s: ``r(s, a_h | θ)`` as ``[..., θ, a_h]`` (a leading state axis is allowed).
        available: which human actions may be chosen, broadcastable to ``potential_s``.
        beta: the robot's ``β``.

    Returns:
        The per-hypothesis predicted policy, same shape as ``potential_s``, zero off ``available``.
    """
    return boltzmann(potential_s, available, beta)


def entropy(log_belief: FloatArray) -> FloatArray:
    """Shannon entropy of beliefs over the last axis, normalised by ``log |Θ^h|`` into ``[0, 1]``.

    With a single hypothesis there is nothing to learn and the entropy is 0 (the authors' code
    divides by ``log 1 = 0`` there).
    """
    n = log_belief.shape[-1]
    if n == 1:
        return np.zeros(log_belief.shape[:-1])
    p = np.exp(log_belief)
    terms = p * np.where(p > 0, log_belief, 0.0)  # 0 log 0 = 0, without computing 0 * -inf
    return np.asarray(np.clip(-terms.sum(axis=-1) / np.log(n), 0.0, 1.0))
