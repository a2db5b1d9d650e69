"""BaISL's information-gain potential and its α switch (Eqs. 6, 7 and 9; Algorithm 2).

The robot cannot move the human's current choice (both act at once), so it values each of its
actions by the *best-case* entropy the human could leave the belief in at the next state.
"""

from __future__ import annotations

import numpy as np

from study.birl import entropy
from study.game import FloatArray, ICPLGame


def best_case_entropy(
    game: ICPLGame, log_belief: FloatArray, potential: FloatArray, beta: float
) -> FloatArray:
    """``H_bc(s') = min_{a_h'} H(b | (s', a_h'))`` for every state ``s'`` (Eq. 7).

    ``H(b | (s', a_h'))`` is the entropy after the BIRL update (Algorithm 1) with the human taking
    ``a_h'`` in ``s'``; the minimum runs over the human's available actions. Returns ``[s']``.
    """
    updated = log_belief[None, None, :] + beta * np.moveaxis(potential, 0, -1)
    updated = updated - np.logaddexp.reduce(updated, axis=-1, keepdims=True)
    conditional = np.where(game.available_human, entropy(updated), np.inf)
    return np.asarray(conditional.min(axis=1))


def information_gain(
    game: ICPLGame,
    s: int,
    log_belief: FloatArray,
    potential: FloatArray,
    predicted_human: FloatArray,
    beta: float,
) -> FloatArray:
    """``I(b, s, a_r) = H(b) - E_{π̂_h, T}[H(b | s, a_r)]`` for every robot action (Eq. 6).

    ``E[H(b | s, a_r)] = Σ_{a_h} Σ_s' T(s'|s, a_r, a_h) π̂_h(a_h|s) H_bc(s')`` with the mixture
    policy ``π̂_h(a_h|s)`` of Algorithm 1, line 9. Returns ``[a_r]``.
    """
    h_next = best_case_entropy(game, log_belief, potential, beta)
    expected = np.einsum("b,abt,t->a", predicted_human, game.T[s], h_next)
    return np.asarray(entropy(log_belief) - expected)


def information_switch(log_belief: FloatArray, predicted_per_hypothesis: FloatArray) -> float:
    """The α switch of Eq. 9, read as the text describes it (§4, §9.2.1).

    The text: α "turns off the information gain boost when the hypotheses with maximum weight
    converge to predicting the same human action". So α = 1 while the top-belief hypotheses share
    *no* most-likely human action in ``s``, and α = 0 once they agree on at least one (in
    particular whenever a single hypothesis holds the maximum). The printed formula takes the
    *size* of that intersection, which would switch the boost on exactly when they agree; we
    follow the text, as the authors' code does.

    Args:
        log_belief: ``log b[θ]``.
        predicted_per_hypothesis: ``π̂_h(a_h | s; θ)`` as ``[θ, a_h]``.
    """
    top = log_belief >= log_belief.max() - 1e-9
    policies = predicted_per_hypothesis[top]
    best = policies >= policies.max(axis=1, keepdims=True) - 1e-12
    shared = np.logical_and.reduce(best, axis=0)
    return 0.0 if shared.any() else 1.0
