"""The Pragmatic-Pedagogic solution (Fisac et al. 2017) as the paper states it (§9.3.1 item 3, §9.3.2 item 3).

The human's Q runs over the state, the robot's belief, both actions and the hypothesis:

    Q(s, b, a_h, a_r; θ) = R_θ(s, a_r, a_h) + γ E_{s', a_h'}[ Q(s', b', a_h', π_r*(s', b'); θ) ]
    b'(θ | s, b, a_r, a_h) ∝ L(a_h | s, a_r, θ) b(θ)
    π_h(a_h | s, b, a_r, θ) ∝ exp(β Q(s, b, a_h, a_r; θ))                      (pedagogic human)
    π_r*(s, b) = argmax_{a_r} Σ_θ b(θ) Σ_{a_h} π_h(a_h | s, b, a_r, θ) Q(s, b, a_h, a_r; θ)

Readings of the open points (see ``docs/science.md``):

- **The robot's best response is taken at the next state** ``(s', b')``, as the equation writes it
  (the authors' code indexed it at ``s``). It weights the human's actions by the pedagogic policy;
  the printed ``Σ_{a_h, θ} Q b`` leaves that weight out, which would make the robot expect every
  human action equally often.
- **The expectation over ``a_h'``** is under the pedagogic policy at the next node.
- **The belief update inside the recursion** uses the *literal* human model ``L(a_h | s, a_r, θ) ∝
  exp(β Q*_θ(s, a_r, a_h))`` (Boltzmann on the full-information joint Q). Written literally, the
  update would use the pedagogic policy of the same node, which depends on that node's Q, which
  depends on the update: a fixed point per node of an exponentially large tree. With the literal
  model the recursion is well defined: the human teaches a robot that reads its actions literally.
  The robot in the actual game (``study.robots.pragped``) and the pedagogic human's model of it update
  with the pedagogic policy, as the issue asks.
- **Which human model the robot reads the human with** (``pedagogic_model``). The paper's Prag-Ped
  human sees the robot's move, ``π_h(a_h | s, b, a_r, θ) ∝ exp(β Q(s, b, a_h, a_r; θ))``, while its
  simulated pedagogic human cannot and "marginalizes out a^r", and the paper says that model "is the
  one used in the Prag-Ped robot's likelihood function". ``"conditioned"`` (the default) is the
  first: the robot's prediction, its best response and its belief update read the human as
  following its move. ``"marginal"`` reads the human everywhere (the recursion's expectation, the
  literal model inside it, the robot's prediction and update) by the marginal policy
  ``π_h(a_h | s, b, θ) ∝ exp(β mean_{a_r} Q(s, b, a_h, a_r; θ))`` over the robot actions available in
  ``s``: the model the pedagogic human acts by. The pedagogic human shares the robot's solution, so
  under either reading the robot's model and the simulated human are one and the same.
- **Finite horizon, exact by default.** A node is ``(t, s, b)``; the belief reached after a sequence of
  joint actions is determined by it, so the recursion is a finite tree, solved with memoisation over
  equal ``(t, s, b)`` nodes. ``lookahead = k`` is the one approximation: below ``k`` levels of the tree
  the belief stops changing (``b' = b``), and the rest of the round is solved by the same backup,
  vectorised over states. ``lookahead=None`` is exact; ``benchmarks/pragped_lookahead.py`` measures
  what a finite lookahead changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from study.birl import check_beta
from study.choice import TIE_TOLERANCE, boltzmann
from study.game import FloatArray, ICPLGame
from study.planning import backward_induction

DEFAULT_LOOKAHEAD = 1
"""Tree levels in which the belief follows the human by default (see ``benchmarks/pragped_lookahead.py``)."""

BELIEF_KEY_DECIMALS = 12
"""Beliefs equal to this many decimals are the same tree node."""

PEDAGOGIC_MODELS = ("conditioned", "marginal")
"""How the solution reads the human: seeing the robot's move, or marginalising it (module docstring)."""


@dataclass(frozen=True, eq=False)
class PedagogicNode:
    """The solution at one node ``(t, s, b)``.

    Attributes:
        Q: ``Q(s, b, a_h, a_r; θ)`` as ``[θ, a_r, a_h]``.
        policy: the pedagogic human ``π_h(a_h | s, b, a_r, θ)`` as ``[θ, a_r, a_h]``.
        robot_scores: ``Σ_θ b(θ) Σ_{a_h} π_h Q`` per robot action; ``-inf`` where unavailable.
        value: the node's value for every hypothesis, ``[θ]``.
    """

    Q: FloatArray
    policy: FloatArray
    robot_scores: FloatArray
    value: FloatArray


def robot_marginal(Q: FloatArray, available_robot: np.ndarray) -> FloatArray:
    """``mean_{a_r} Q[..., s, a_r, a_h]`` over the robot actions available in ``s``, keeping the ``a_r`` axis.

    ``available_robot[s, a_r]`` broadcasts against the last three axes ``[s, a_r, a_h]`` of ``Q``.
    """
    mask = available_robot[:, :, None]
    total = np.where(mask, Q, 0.0).sum(axis=-2, keepdims=True)
    return np.asarray(total / mask.sum(axis=-2, keepdims=True))


def human_policy(
    Q: FloatArray, available_robot: np.ndarray, available_human: np.ndarray, beta: float, model: str
) -> FloatArray:
    """The human model ``π_h[..., s, a_r, a_h]`` of a ``pedagogic_model`` reading of ``Q[..., s, a_r, a_h]``.

    ``"conditioned"``: ``∝ exp(β Q(s, a_r, a_h))`` for each robot action. ``"marginal"``:
    ``∝ exp(β mean_{a_r} Q(s, a_r, a_h))``, the same for every robot action.
    """
    values = Q if model == "conditioned" else robot_marginal(Q, available_robot)
    return np.asarray(np.broadcast_to(boltzmann(values, available_human[:, None, :], beta), Q.shape))


def _backup(
    Q: FloatArray,
    belief: FloatArray,
    available_robot: np.ndarray,
    available_human: np.ndarray,
    beta: float,
    model: str,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The pedagogic policy, the robot's scores and the value from ``Q[b, θ, s, a_r, a_h]``.

    ``b`` indexes beliefs (``belief[b, θ]``) and ``s`` states (``available_*[s, a]``), so one call
    backs up many nodes. The robot's best response is uniform over tied best actions, so the value
    is a deterministic function of the node. Returns ``policy[b, θ, s, a_r, a_h]``,
    ``scores[b, s, a_r]`` and ``value[b, θ, s]``.
    """
    policy = human_policy(Q, available_robot, available_human, beta, model)
    expected = (policy * Q).sum(axis=-1)
    scores = np.where(available_robot, np.einsum("bq,bqsa->bsa", belief, expected), -np.inf)
    best = scores >= scores.max(axis=-1, keepdims=True) - TIE_TOLERANCE
    weights = best / best.sum(axis=-1, keepdims=True)
    value = (weights[:, None] * expected).sum(axis=-1)
    return policy, scores, value


def check_pedagogic_model(model: str) -> None:
    """Raise ``ValueError`` unless ``model`` is one of ``PEDAGOGIC_MODELS``."""
    if model not in PEDAGOGIC_MODELS:
        raise ValueError(f"pedagogic_model must be one of {PEDAGOGIC_MODELS}, got {model!r}")


def literal_likelihood(game: ICPLGame, beta: float, model: str) -> FloatArray:
    """The literal model inside the recursion, ``[θ, t, s, a_r, a_h]``.

    ``L(a_h | s, a_r, θ) ∝ exp(β Q*_θ(t, s, a_r, a_h))`` on the full-information joint ``Q*_θ``
    (backward induction with the game's ``γ``), read by ``model`` as ``human_policy`` reads the
    pedagogic ``Q``: conditioned on the robot action, or on its mean over the available ones.
    """
    Q = np.stack(
        [
            backward_induction(game, game.expected_composite_reward[q], gamma=game.gamma)
            for q in range(game.n_hypotheses)
        ]
    )
    Q = np.where(np.isfinite(Q), Q, 0.0)  # unavailable joint actions: never taken, any finite value
    return human_policy(Q, game.available_robot, game.available_human, beta, model)


def belief_key(belief: FloatArray) -> bytes:
    """A hashable key under which equal beliefs meet as one node."""
    return np.round(belief, BELIEF_KEY_DECIMALS).tobytes()


@dataclass(frozen=True, eq=False)
class PragPedSolution:
    """The pragmatic-pedagogic solution of one game, computed lazily node by node.

    Args:
        game: the ICPL game.
        beta: the ``β`` of the pedagogic policy and of the literal model inside the recursion.
        lookahead: levels of the tree in which the belief follows the human's actions; ``None``
            (exact) follows it to the end of the round.
        pedagogic_model: ``"conditioned"`` or ``"marginal"``, the human model of the whole
            solution (module docstring).
    """

    game: ICPLGame
    beta: float = 1.0
    lookahead: int | None = None
    pedagogic_model: str = "conditioned"
    _nodes: dict[tuple[int, int, bytes, int], PedagogicNode] = field(default_factory=dict, repr=False)
    _frozen: dict[bytes, FloatArray] = field(default_factory=dict, repr=False)
    _literal: list[FloatArray] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        check_beta(self.beta, allow_infinite=False)
        if self.lookahead is not None and self.lookahead < 0:
            raise ValueError(f"lookahead must be None or non-negative, got {self.lookahead}")
        check_pedagogic_model(self.pedagogic_model)

    @property
    def literal_likelihood(self) -> FloatArray:
        """``L(a_h | s, a_r, θ)`` at step ``t`` as ``[θ, t, s, a_r, a_h]`` (``literal_likelihood``)."""
        if not self._literal:
            self._literal.append(literal_likelihood(self.game, self.beta, self.pedagogic_model))
        return self._literal[0]

    def node(self, t: int, s: int, belief: FloatArray) -> PedagogicNode:
        """The solution at step ``t`` of a round, state ``s`` and robot belief ``b``."""
        game = self.game
        game.check_state(s)
        if not 0 <= t < game.horizon:
            raise ValueError(f"step {t} is outside the round's horizon of {game.horizon} steps")
        depth = game.horizon if self.lookahead is None else self.lookahead
        return self._node(t, s, np.asarray(belief, dtype=float), depth)

    def _node(self, t: int, s: int, belief: FloatArray, depth: int) -> PedagogicNode:
        key = (t, s, belief_key(belief), depth)
        cached = self._nodes.get(key)
        if cached is not None:
            return cached
        game = self.game
        n_theta = game.n_hypotheses
        continuation = np.zeros((n_theta, game.n_robot_actions, game.n_human_actions))
        if t + 1 < game.horizon:
            joint = list(zip(*np.nonzero(game.available_joint[s]), strict=True))
            children = [belief] * len(joint)
            if depth > 0:
                literal = self.literal_likelihood[:, t, s]
                children = [belief * literal[:, a_r, a_h] for a_r, a_h in joint]
                children = [child / child.sum() for child in children]
            if depth <= 1:
                self._solve_frozen(children)
            for (a_r, a_h), child_belief in zip(joint, children, strict=True):
                for s_next in np.flatnonzero(game.T[s, a_r, a_h]):
                    value = self._value(t + 1, int(s_next), child_belief, depth - 1)
                    continuation[:, a_r, a_h] += game.T[s, a_r, a_h, s_next] * value
        Q = game.expected_composite_reward[:, s] + game.gamma * continuation
        policy, scores, value = _backup(
            Q[None, :, None],
            belief[None],
            game.available_robot[s][None],
            game.available_human[s][None],
            self.beta,
            self.pedagogic_model,
        )
        node = PedagogicNode(Q=Q, policy=policy[0, :, 0], robot_scores=scores[0, 0], value=value[0, :, 0])
        self._nodes[key] = node
        return node

    def _value(self, t: int, s: int, belief: FloatArray, depth: int) -> FloatArray:
        if self.game.terminal[s]:
            return np.zeros(self.game.n_hypotheses)
        if depth <= 0:
            return self._frozen_values(belief)[t, :, s]
        return self._node(t, s, belief, depth).value

    def _frozen_values(self, belief: FloatArray) -> FloatArray:
        """``V[t, θ, s]`` of the recursion with the belief held at ``b`` for the rest of the round."""
        self._solve_frozen([belief])
        return self._frozen[belief_key(belief)]

    def _solve_frozen(self, beliefs: list[FloatArray]) -> None:
        """Solve the frozen-belief recursion for every new belief in one batched backward pass."""
        missing = {belief_key(b): b for b in beliefs}
        missing = {key: b for key, b in missing.items() if key not in self._frozen}
        if not missing:
            return
        game = self.game
        batch = np.stack(list(missing.values()))
        V = np.zeros((game.horizon + 1, len(batch), game.n_hypotheses, game.n_states))
        S, A_r, A_h = game.n_states, game.n_robot_actions, game.n_human_actions
        T = game.T.reshape(S * A_r * A_h, S)
        for t in range(game.horizon - 1, -1, -1):
            # Σ_s' T[s, a_r, a_h, s'] V[b, θ, s'] as one matrix product, laid out [b, θ, s, a_r, a_h].
            continuation = (T @ V[t + 1].reshape(-1, S).T).reshape(S, A_r, A_h, len(batch), -1)
            Q = game.expected_composite_reward[None] + game.gamma * continuation.transpose(3, 4, 0, 1, 2)
            _, _, V[t] = _backup(
                Q, batch, game.available_robot, game.available_human, self.beta, self.pedagogic_model
            )
            V[t][..., game.terminal] = 0.0
        for i, key in enumerate(missing):
            self._frozen[key] = V[:, i]

    def update_log_belief(
        self, log_belief: FloatArray, t: int, step_state: int, a_r: int, a_h: int
    ) -> FloatArray:
        """``b'(θ) ∝ π_h(a_h | s, b, a_r, θ) b(θ)``: the pragmatic robot's update (§9.3.2 item 3)."""
        node = self.node(t, step_state, np.exp(log_belief))
        likelihood = node.policy[:, a_r, a_h]
        if not np.all(likelihood > 0):
            raise ValueError(f"human action {a_h} is not available in state {step_state}")
        updated = log_belief + np.log(likelihood)
        return np.asarray(updated - np.logaddexp.reduce(updated))
