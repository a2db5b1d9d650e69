"""Value-based planning over joint actions (Eq. 5, Algorithms 2 and 5) and the optimum.

Every planner here is finite-horizon backward induction over the round's ``horizon``: a round is
cut after ``horizon`` steps, so the exact values are time-indexed. ``Q[t, s, a_r, a_h]`` is the
value of the joint action ``(a_r, a_h)`` in ``s`` when ``t`` steps of the round have been taken
(``horizon - t`` remain, this one included); ``V[t, s]`` is its maximum over available joint
actions, and ``V[horizon, s] = 0``.
"""

from __future__ import annotations

import numpy as np

from study.game import FloatArray, ICPLGame


def backward_induction(game: ICPLGame, expected_reward: FloatArray, *, gamma: float) -> FloatArray:
    """Solve ``Q(s, a_r, a_h) = r(s, a_r, a_h) + γ Σ_s' T(s'|s, a_r, a_h) V(s')`` (Eq. 5).

    Args:
        game: the game whose transition and availability are used.
        expected_reward: ``r[s, a_r, a_h]``, the reward expected over ``s'`` for each joint action.
        gamma: the discount ``γ``.

    Returns:
        ``Q[t, s, a_r, a_h]`` for ``t = 0 .. horizon - 1``; unavailable joint actions are ``-inf``.
    """
    shape = game.available_joint.shape
    if expected_reward.shape != shape:
        raise ValueError(f"expected_reward must have shape {shape}, got {expected_reward.shape}")
    # Joint actions flattened: each backup is one matrix-vector product and one row maximum.
    S, H = game.n_states, game.horizon
    T = game.T.reshape(-1, S)
    r = expected_reward.reshape(S, -1)
    blocked = ~game.available_joint.reshape(S, -1)
    Q = np.empty((H, *r.shape))
    V = np.zeros(S)
    for t in range(H - 1, -1, -1):
        q = Q[t]
        q[...] = (T @ V).reshape(r.shape)
        q *= gamma
        q += r
        np.copyto(q, -np.inf, where=blocked)
        V = q.max(axis=1)
    return Q.reshape(H, *shape)


def belief_expected_reward(game: ICPLGame, belief: FloatArray) -> FloatArray:
    """``Σ_θ b(θ) Σ_s' T R_θ`` as ``[s, a_r, a_h]``: the reward Eq. 5 plans with."""
    return np.asarray(game.expected_known_reward + np.tensordot(belief, game.expected_human_reward, axes=1))


def optimal_return(game: ICPLGame, theta: int, *, robot_action: int | None = None) -> float:
    """The full-information optimum of one round: the best undiscounted composite return.

    This is the denominator of "% of optimal" (section 5): joint actions chosen with the true
    ``θ^h`` known, from the initial state, over at most ``horizon`` steps. With ``robot_action``
    the robot is held to that one action in every state (it must be available everywhere): the
    best a team can do with, say, a robot that always waits.
    """
    reward = game.expected_composite_reward[theta]
    if robot_action is not None:
        if not (0 <= robot_action < game.n_robot_actions and game.available_robot[:, robot_action].all()):
            raise ValueError(f"robot action {robot_action} is not available in every state")
        reward = np.where(np.arange(game.n_robot_actions)[None, :, None] == robot_action, reward, -np.inf)
    Q = backward_induction(game, reward, gamma=1.0)
    return float(Q[0, game.initial_state].max())
