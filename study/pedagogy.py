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

How it is computed. A node's arrays are laid out ``[n, θ, a_h, a_r, s]`` (``n`` indexing nodes,
``s`` the states), so that every sum and maximum over actions and hypotheses runs over whole rows.
The frozen-belief backup of the rest of a round splits in two: the human's response
``Σ_{a_h} π_h Q`` to a continuation ``V(s', ·)`` does not depend on the robot's belief (the belief
reaches it only through ``V``), and the robot's backup from it depends on the belief only through
its tied best actions. ``_ContinuationGraph`` computes each response once per continuation met and
each backup once per (continuation, best actions), so a batched backward pass computes the
robot's scores per belief and little else once a game has met its continuations. Availability
enters as additive ``0`` / ``-inf`` arrays and ``0`` / ``1`` weights, so that no reduction needs a
``where`` and no ``-inf`` reaches ``exp``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from study.birl import check_beta
from study.choice import TIE_TOLERANCE
from study.game import BoolArray, FloatArray, ICPLGame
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


@dataclass(frozen=True, eq=False)
class Availability:
    """Which actions each state offers, in the shapes the batched arrays ``[n, θ, a_h, a_r, s]`` need.

    Attributes:
        robot: ``[a_r, s]``, true where the robot action is available.
        robot_blocked: ``[a_r, s]``, ``0`` where available and ``-inf`` where not.
        human: ``[a_h, 1, s]``, ``1.0`` where the human action is available and ``0.0`` where not.
        human_blocked: ``[a_h, 1, s]``, ``0`` where available and ``-inf`` where not.
    """

    robot: BoolArray
    robot_blocked: FloatArray
    human: FloatArray
    human_blocked: FloatArray

    @classmethod
    def of(cls, available_robot: BoolArray, available_human: BoolArray) -> Availability:
        """From ``available_robot[a_r, s]`` and ``available_human[a_h, s]``."""
        human = available_human[:, None, :]
        blocked = np.where(available_robot, 0.0, -np.inf)
        return cls(available_robot, blocked, human.astype(float), np.where(human, 0.0, -np.inf))

    def at(self, s: int) -> Availability:
        """The masks of the single state ``s`` (a last axis of length one)."""
        one = slice(s, s + 1)
        return Availability(
            self.robot[:, one], self.robot_blocked[:, one], self.human[..., one], self.human_blocked[..., one]
        )


def robot_marginal(Q: FloatArray, available_robot: np.ndarray) -> FloatArray:
    """``mean_{a_r} Q[n, θ, a_h, a_r, s]`` over the robot actions available in ``s``, keeping ``a_r``.

    ``available_robot[a_r, s]`` says which robot actions are available in each state.
    """
    total = np.where(available_robot, Q, 0.0).sum(axis=3, keepdims=True)
    return np.asarray(total / available_robot.sum(axis=0, keepdims=True))


def _boltzmann_weights(
    values: FloatArray, human: FloatArray, human_blocked: FloatArray | None, beta: float
) -> tuple[FloatArray, FloatArray]:
    """``exp(β (values − max))`` over the human's actions (axis 2), and its sum over them.

    ``human`` is ``1.0`` where a human action is available and ``0.0`` where not, ``human_blocked``
    ``0`` and ``-inf``; both broadcast against ``values``, which must be finite everywhere (as it is
    when built from a game's finite arrays). An unavailable action weighs 0: its exponent is set to
    0 first, since exp of ``-inf`` would leave numpy's vector loop. ``human_blocked`` is ``None``
    when the unavailable actions' values already stand in for available ones (the maximum over
    every action is then the maximum over the available ones).
    """
    top = values if human_blocked is None else values + human_blocked
    weights = values - top.max(axis=2, keepdims=True)
    weights *= beta * human
    np.exp(weights, out=weights)
    weights *= human
    return weights, weights.sum(axis=2, keepdims=True)


def _human_values(Q: FloatArray, available: Availability, model: str) -> FloatArray:
    """What the human model of ``model`` chooses by: ``Q[n, θ, a_h, a_r, s]`` or its mean over ``a_r``."""
    return Q if model == "conditioned" else robot_marginal(Q, available.robot)


def human_policy(
    Q: FloatArray, available_robot: np.ndarray, available_human: np.ndarray, beta: float, model: str
) -> FloatArray:
    """The human model ``π_h[n, θ, a_h, a_r, s]`` of a ``pedagogic_model`` reading of ``Q`` (same axes).

    ``"conditioned"``: ``∝ exp(β Q(s, a_r, a_h))`` for each robot action. ``"marginal"``:
    ``∝ exp(β mean_{a_r} Q(s, a_r, a_h))``, the same for every robot action. ``available_*[a, s]``.
    """
    available = Availability.of(available_robot, available_human)
    values = _human_values(Q, available, model)
    weights, total = _boltzmann_weights(values, available.human, available.human_blocked, beta)
    return np.asarray(np.broadcast_to(weights / total, Q.shape))


def _robot_best(
    expected: FloatArray, belief: FloatArray, robot_blocked: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """The robot's scores ``Σ_θ b(θ) Σ_{a_h} π_h Q`` and its tied best actions ``π_r*``.

    ``expected[n, θ, a_r, s]`` is the human's response ``Σ_{a_h} π_h Q``, ``belief[n, θ]`` each
    node's belief and ``robot_blocked[a_r, s]`` is ``-inf`` where a robot action is unavailable.
    Returns ``scores[n, a_r, s]`` (``-inf`` where unavailable) and ``best[n, a_r, s]``, true for
    the actions within ``TIE_TOLERANCE`` of the best.
    """
    n, n_theta = belief.shape
    scores = np.matmul(belief[:, None, :], expected.reshape(n, n_theta, -1)).reshape(n, *expected.shape[2:])
    scores += robot_blocked
    top = scores.max(axis=1, keepdims=True)
    top -= TIE_TOLERANCE
    return scores, scores >= top


def _robot_value(best: BoolArray, expected: FloatArray) -> FloatArray:
    """``V[n, θ, s]`` of the robot's best response, uniform over its tied ``best[n, a_r, s]`` actions.

    The uniform tie-break makes the value a deterministic function of the node.
    """
    weights = best / best.sum(axis=1, keepdims=True)
    return np.asarray(np.einsum("nas,nqas->nqs", weights, expected))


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
    # [θ, t, s, a_r, a_h] <-> [t, θ, a_h, a_r, s], the batched layout with the steps as its nodes.
    axes = (1, 0, 4, 3, 2)
    policy = human_policy(Q.transpose(axes), game.available_robot.T, game.available_human.T, beta, model)
    return np.ascontiguousarray(policy.transpose(axes))


def belief_key(belief: FloatArray) -> bytes:
    """A hashable key under which equal beliefs meet as one node."""
    return belief_keys(belief[None])[0]


def belief_keys(beliefs: FloatArray) -> list[bytes]:
    """``belief_key`` of every row of ``beliefs[k, θ]``."""
    return [row.tobytes() for row in np.round(beliefs, BELIEF_KEY_DECIMALS)]


class _Rows:
    """A growing stack of equal-shaped arrays, gathered by index."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.array = np.zeros((32, *shape))
        self.size = 0

    def extend(self, count: int) -> FloatArray:
        """``count`` new rows, zero, for the caller to fill."""
        if self.size + count > len(self.array):
            grown = np.zeros((2 * (self.size + count), *self.array.shape[1:]))
            grown[: self.size] = self.array[: self.size]
            self.array = grown
        self.size += count
        return self.array[self.size - count : self.size]


class _ContinuationGraph:
    """The frozen-belief backup ``V ↦ V'`` as a graph over the continuations ``V[θ, s]`` met in a game.

    Each continuation met gets an id, once per content (its bytes): its values and the human's
    response to it, ``Σ_{a_h} π_h Q`` with ``Q = E_T[C] + γ Σ_s' T V``. That response depends on
    the continuation alone, not on the step or the robot's belief; the robot's backup from it
    depends on the belief only through the robot's tied best actions ``π_r*``. So a backup is an
    edge ``(id, best actions) ↦ id'``, computed once and then followed by every belief, step and
    node that meets it again (most of them, near the end of a round): only the robot's scores are
    computed per belief.

    A response is computed only for the pairs ``g = (a_r, s)`` of a robot action available in a
    state that is not terminal, as ``Q[n, θ, a_h, g]``, in which an unavailable human action stands
    in for an available one of its pair (the same ``T`` and ``E_T[C]``, so the same ``Q``: the
    maximum over ``a_h`` is the one over the available actions) and then weighs 0. It is stored as
    ``[θ, a_r, s]``, 0 elsewhere: a terminal state then has the value 0 that it must have, and an
    unavailable robot action, which the robot never takes, a finite one.
    """

    ZERO = 0
    """The id of the continuation ``V = 0`` after the round's last step."""

    def __init__(self, solution: PragPedSolution) -> None:
        game = solution.game
        self._solution = solution
        robot, state = np.nonzero(game.available_robot.T & ~game.terminal)
        self._pairs = robot, state
        available = game.available_human[state]  # [g, a_h]
        human = np.where(available, np.arange(game.n_human_actions), available.argmax(axis=1)[:, None])
        pair = state[:, None], robot[:, None], human  # each unavailable human action's stand-in
        # γ T as [s', (a_h, g)], so that ``V @ T`` is ``γ Σ_s' T V``; E_T[C] as [θ, a_h, g].
        transition = game.gamma * game.T[pair].transpose(2, 1, 0)
        self._transition = np.ascontiguousarray(transition.reshape(game.n_states, -1))
        reward = game.expected_composite_reward[:, pair[0], pair[1], pair[2]]
        self._reward = np.ascontiguousarray(reward.transpose(0, 2, 1))
        self._shape = (game.n_hypotheses, game.n_human_actions, len(state))
        self._human = available.T.astype(float)
        # ``values @ robot_mean`` is the mean over the robot actions available in each pair's state.
        same_state = state[:, None] == state[None, :]
        self._robot_mean = same_state / same_state.sum(axis=0, keepdims=True)
        self._values = _Rows((game.n_hypotheses, game.n_states))
        self._responses = _Rows((game.n_hypotheses, game.n_robot_actions, game.n_states))
        self._by_content: dict[bytes, int] = {}
        self._edges: dict[tuple[int, bytes], int] = {}
        self.add(np.zeros((1, game.n_hypotheses, game.n_states)))

    def values(self, ids: list[int]) -> FloatArray:
        """``V[n, θ, s]`` of the continuations ``ids``."""
        return np.asarray(self._values.array.take(ids, axis=0))

    def backup(self, ids: list[int], beliefs: FloatArray) -> list[int]:
        """The ids of ``V'(s) = Σ_{a_r} π_r*(a_r | s, b) Σ_{a_h} π_h Q`` from each continuation and belief."""
        expected = self._responses.array.take(ids, axis=0)
        _, best = _robot_best(expected, beliefs, self._solution.availability.robot_blocked)
        edges = [(i, row.tobytes()) for i, row in zip(ids, best, strict=True)]
        new: dict[tuple[int, bytes], int] = {}
        for n, edge in enumerate(edges):
            if edge not in self._edges and edge not in new:
                new[edge] = n
        if new:
            rows = list(new.values())
            targets = self.add(_robot_value(best[rows], expected[rows]))
            self._edges.update(zip(new, targets, strict=True))
        return [self._edges[edge] for edge in edges]

    def add(self, values: FloatArray) -> list[int]:
        """The ids of the continuations ``values[n, θ, s]``, computing the responses to new ones."""
        keys = [row.tobytes() for row in values]
        new: dict[bytes, int] = {}
        for n, key in enumerate(keys):
            if key not in self._by_content and key not in new:
                new[key] = n
        if new:
            continuations = values[list(new.values())]
            first = self._values.size
            self._values.extend(len(new))[...] = continuations
            robot, state = self._pairs
            self._responses.extend(len(new))[:, :, robot, state] = self._respond(continuations)
            self._by_content.update({key: first + j for j, key in enumerate(new)})
        return [self._by_content[key] for key in keys]

    def _respond(self, continuations: FloatArray) -> FloatArray:
        """``Σ_{a_h} π_h Q`` as ``[n, θ, g]`` for the continuations ``V[n, θ, s']``."""
        solution = self._solution
        Q = (continuations.reshape(-1, solution.game.n_states) @ self._transition).reshape(
            len(continuations), *self._shape
        )
        Q += self._reward
        values = Q if solution.pedagogic_model == "conditioned" else Q @ self._robot_mean
        weights, total = _boltzmann_weights(values, self._human, None, solution.beta)
        return np.asarray(np.einsum("nqhg,nqhg->nqg", weights, Q) / total[:, :, 0])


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

    @cached_property
    def availability(self) -> Availability:
        """The game's action masks in the batched layout."""
        return Availability.of(self.game.available_robot.T, self.game.available_human.T)

    @cached_property
    def _graph(self) -> _ContinuationGraph:
        return _ContinuationGraph(self)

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
        continuation = np.zeros((game.n_hypotheses, game.n_robot_actions, game.n_human_actions))
        if t + 1 < game.horizon:
            robot, human = np.nonzero(game.available_joint[s])
            if depth > 0:  # b'(θ) ∝ L(a_h | s, a_r, θ) b(θ) for each joint action
                children = belief * self.literal_likelihood[:, t, s, robot, human].T
                children /= children.sum(axis=1, keepdims=True)
            else:
                children = np.broadcast_to(belief, (len(robot), game.n_hypotheses))
            if depth <= 1:
                values = self._solve_frozen(children, t + 1)
            else:
                values = self._child_values(children, t + 1, game.T[s, robot, human], depth - 1)
            # E_{s'}[V(s', b')]: terminal states have no value (zero in ``values``).
            continuation[:, robot, human] = np.einsum("ks,kqs->qk", game.T[s, robot, human], values)
        Q = game.expected_composite_reward[:, s] + game.gamma * continuation
        batched = Q.transpose(0, 2, 1)[None, ..., None]  # [n, θ, a_h, a_r, s] with one node and one state
        available = self.availability.at(s)
        values = _human_values(batched, available, self.pedagogic_model)
        weights, total = _boltzmann_weights(values, available.human, available.human_blocked, self.beta)
        policy = np.broadcast_to(weights / total, batched.shape)
        expected = np.asarray((weights * batched).sum(axis=2) / total[:, :, 0])
        scores, best = _robot_best(expected, belief[None], available.robot_blocked)
        value = _robot_value(best, expected)
        node = PedagogicNode(
            Q=Q,
            policy=policy[0, ..., 0].transpose(0, 2, 1),
            robot_scores=scores[0, :, 0],
            value=value[0, :, 0],
        )
        self._nodes[key] = node
        return node

    def _child_values(self, children: FloatArray, t: int, transition: FloatArray, depth: int) -> FloatArray:
        """``V[k, θ, s']`` of the nodes ``(t, s', b_k)`` that ``transition[k, s']`` reaches (else 0)."""
        values = np.zeros((*children.shape, self.game.n_states))
        for k, child in enumerate(children):
            for s_next in np.flatnonzero(transition[k] * ~self.game.terminal):
                values[k, :, s_next] = self._node(t, int(s_next), child, depth).value
        return values

    def _solve_frozen(self, beliefs: FloatArray, first: int) -> FloatArray:
        """``V[k, θ, s]`` at step ``first``, each belief ``beliefs[k]`` held fixed for the rest of the round.

        Every belief not solved before from ``first`` is solved in one batched backward pass.
        """
        keys = [(first, key) for key in belief_keys(beliefs)]
        missing = {key: b for key, b in zip(keys, beliefs, strict=True) if key not in self._frozen}
        if missing:
            batch = np.array(list(missing.values()))
            ids = [_ContinuationGraph.ZERO] * len(missing)
            for _ in range(self.game.horizon - 1, first - 1, -1):
                ids = self._graph.backup(ids, batch)
            for key, value in zip(missing, self._graph.values(ids), strict=True):
                self._frozen[key] = value
        return np.array([self._frozen[key] for key in keys])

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
