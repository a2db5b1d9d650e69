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

How it is computed. The recursion's arrays are laid out ``[θ, a_h, a_r, s, n]``, ``n`` indexing
nodes (or steps), so that every sum and maximum over actions and hypotheses runs over whole rows.
The backup splits in two: the human's response ``Σ_{a_h} π_h Q`` to a continuation ``V(s', ·)``
does not depend on the robot's belief (the belief reaches it only through ``V``), while the robot's
best response and the node's value do. Beliefs whose rest of the round has the same values, and the
nodes of later steps that meet them again, share one human response (``_human_responses``), so
most steps of a batched backward pass are only the robot's half.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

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
    """``mean_{a_r} Q[θ, a_h, a_r, s, n]`` over the robot actions available in ``s``, keeping ``a_r``.

    ``available_robot[a_r, s]`` says which robot actions are available in each state.
    """
    mask = available_robot[None, None, :, :, None]
    total = np.where(mask, Q, 0.0).sum(axis=2, keepdims=True)
    return np.asarray(total / mask.sum(axis=2, keepdims=True))


def human_policy(
    Q: FloatArray, available_robot: np.ndarray, available_human: np.ndarray, beta: float, model: str
) -> FloatArray:
    """The human model ``π_h[θ, a_h, a_r, s, n]`` of a ``pedagogic_model`` reading of ``Q`` (same axes).

    ``"conditioned"``: ``∝ exp(β Q(s, a_r, a_h))`` for each robot action. ``"marginal"``:
    ``∝ exp(β mean_{a_r} Q(s, a_r, a_h))``, the same for every robot action. ``available_*[a, s]``.
    """
    values = Q if model == "conditioned" else robot_marginal(Q, available_robot)
    policy = boltzmann(values, available_human[None, :, None, :, None], beta, axis=1)
    return np.asarray(np.broadcast_to(policy, Q.shape))


def _human_response(
    Q: FloatArray, available_robot: np.ndarray, available_human: np.ndarray, beta: float, model: str
) -> tuple[FloatArray, FloatArray]:
    """The pedagogic policy and what it expects, ``Σ_{a_h} π_h Q``, from ``Q[θ, a_h, a_r, s, n]``.

    Returns ``policy[θ, a_h, a_r, s, n]`` (``human_policy``) and ``expected[θ, a_r, s, n]``; the
    robot's belief enters only through ``Q``.
    """
    policy = human_policy(Q, available_robot, available_human, beta, model)
    return policy, (policy * Q).sum(axis=1)


def _robot_response(
    expected: FloatArray, belief: FloatArray, available_robot: np.ndarray
) -> tuple[FloatArray, FloatArray]:
    """The robot's scores ``Σ_θ b(θ) Σ_{a_h} π_h Q`` and the value of its best response ``π_r*``.

    ``expected[θ, a_r, s, n]`` comes from ``_human_response``, ``belief[θ, n]`` is each node's
    belief and ``available_robot[a_r, s]`` the robot's actions. The best response is uniform over
    tied best actions, so the value is a deterministic function of the node. Returns
    ``scores[a_r, s, n]`` (``-inf`` where unavailable) and ``value[θ, s, n]``.
    """
    blocked = np.where(available_robot, 0.0, -np.inf)[:, :, None]
    scores = np.einsum("qn,qasn->asn", belief, expected) + blocked
    best = scores >= scores.max(axis=0) - TIE_TOLERANCE
    weights = best / best.sum(axis=0)
    return scores, np.einsum("asn,qasn->qsn", weights, expected)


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
    # [θ, t, s, a_r, a_h] <-> [θ, a_h, a_r, s, t], the recursion's layout with the steps as its nodes.
    policy = human_policy(
        Q.transpose(0, 4, 3, 2, 1), game.available_robot.T, game.available_human.T, beta, model
    )
    return np.ascontiguousarray(policy.transpose(0, 4, 3, 2, 1))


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
    _frozen: dict[tuple[int, bytes], FloatArray] = field(default_factory=dict, repr=False)
    _responses: dict[bytes, FloatArray] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        check_beta(self.beta, allow_infinite=False)
        if self.lookahead is not None and self.lookahead < 0:
            raise ValueError(f"lookahead must be None or non-negative, got {self.lookahead}")
        check_pedagogic_model(self.pedagogic_model)
        _ = self.literal_likelihood  # a function of the game alone: computed once here, not in a decision

    @cached_property
    def literal_likelihood(self) -> FloatArray:
        """``L(a_h | s, a_r, θ)`` at step ``t`` as ``[θ, t, s, a_r, a_h]`` (``literal_likelihood``)."""
        return literal_likelihood(self.game, self.beta, self.pedagogic_model)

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
            frozen = self._solve_frozen(children, t + 1) if depth <= 1 else None
            for i, ((a_r, a_h), child_belief) in enumerate(zip(joint, children, strict=True)):
                for s_next in np.flatnonzero(game.T[s, a_r, a_h] * ~game.terminal):  # terminal: no value
                    if frozen is None:
                        value = self._node(t + 1, int(s_next), child_belief, depth - 1).value
                    else:
                        value = frozen[i][t + 1, :, s_next]
                    continuation[:, a_r, a_h] += game.T[s, a_r, a_h, s_next] * value
        Q = game.expected_composite_reward[:, s] + game.gamma * continuation
        available_robot, available_human = game.available_robot[s][:, None], game.available_human[s][:, None]
        policy, expected = _human_response(
            Q.transpose(0, 2, 1)[..., None, None],
            available_robot,
            available_human,
            self.beta,
            self.pedagogic_model,
        )
        scores, value = _robot_response(expected, belief[:, None], available_robot)
        node = PedagogicNode(
            Q=Q,
            policy=policy[..., 0, 0].transpose(0, 2, 1),
            robot_scores=scores[:, 0, 0],
            value=value[:, 0, 0],
        )
        self._nodes[key] = node
        return node

    def _solve_frozen(self, beliefs: list[FloatArray], first: int) -> list[FloatArray]:
        """``V[t, θ, s]`` for ``t ≥ first`` with each belief held fixed for the rest of the round.

        Every belief not solved before from ``first`` is solved in one batched backward pass.
        """
        keys = [(first, belief_key(b)) for b in beliefs]
        missing = {key: b for key, b in zip(keys, beliefs, strict=True) if key not in self._frozen}
        if missing:
            game = self.game
            batch = np.stack(list(missing.values()), axis=1)
            V = np.zeros((game.horizon + 1, game.n_hypotheses, game.n_states, len(missing)))
            for t in range(game.horizon - 1, first - 1, -1):
                _, V[t] = _robot_response(self._human_responses(V[t + 1]), batch, game.available_robot.T)
                V[t][:, game.terminal] = 0.0
            for i, key in enumerate(missing):
                self._frozen[key] = V[..., i]
        return [self._frozen[key] for key in keys]

    def _human_responses(self, continuations: FloatArray) -> FloatArray:
        """``Σ_{a_h} π_h Q`` as ``[θ, a_r, s, n]`` for every continuation ``V[θ, s', n]``, memoised.

        ``Q = E_T[C] + γ Σ_s' T V`` and the human's response to it depend on the continuation
        alone, not on the step or the robot's belief, so the beliefs, steps and nodes that meet one
        continuation (most of them, near the end of a round) share its response.
        """
        game = self.game
        keys = [column.tobytes() for column in continuations.transpose(2, 0, 1)]
        new = {key: i for i, key in enumerate(keys) if key not in self._responses}
        if new:
            reward, transition = self._layout
            Q = (transition @ continuations[..., list(new.values())]).reshape(
                game.n_hypotheses, game.n_human_actions, game.n_robot_actions, game.n_states, len(new)
            )
            Q *= game.gamma
            Q += reward
            available = game.available_robot.T, game.available_human.T
            _, expected = _human_response(Q, *available, self.beta, self.pedagogic_model)
            for j, key in enumerate(new):
                self._responses[key] = expected[..., j].copy()
        return np.stack([self._responses[key] for key in keys], axis=-1)

    @cached_property
    def _layout(self) -> tuple[FloatArray, FloatArray]:
        """``E_T[C]`` as ``[θ, a_h, a_r, s, 1]`` and ``T`` with rows ``(a_h, a_r, s)``."""
        game = self.game
        reward = game.expected_composite_reward.transpose(0, 3, 2, 1)[..., None]
        transition = game.T.transpose(2, 1, 0, 3).reshape(-1, game.n_states)
        return np.ascontiguousarray(reward), np.ascontiguousarray(transition)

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
