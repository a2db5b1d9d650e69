"""MaxEnt IRL over joint actions (Ziebart et al. 2008), the paper's baseline (§5; §9.3.2, item 4).

The robot fits one reward ``f(s, a_r, a_h, s') = w · φ[s, a_r, a_h, s']`` over the game's
``reward_features`` to every joint trajectory observed so far, each round one demonstration of a
single soft-optimal *team*. It knows nothing of the task / robot / human decomposition and never
reads ``R_task``, ``R_robot`` or ``R_human``. It plans with the learned expected reward
``Σ_s' T f`` by backward induction (Eq. 5, ``study.planning``) and acts by
``π_r*(s) = argmax_{a_r} Σ_{a_h} Q(s, a_r, a_h; f)`` (§9.3.2, item 4).

Index convention (as in ``study.planning``): ``t`` steps of the round have been taken, ``H`` is
``game.horizon``, and ``a = (a_r, a_h)`` is a joint action.

- ``phi[s, a_r, a_h, f] = Σ_s' T(s'|s, a) φ[s, a, s', f]``, zero from terminal states.
- The soft backup, Ziebart et al. 2008, Algorithm 1, backward pass, in log space
  (``V = log Z``; Ziebart 2010, Eqs. 9.1-9.3): ``Q[t, s, a] = w · phi[s, a] + Σ_s' T V[t + 1, s']``,
  ``V[t, s] = log Σ_{a ∈ A(s)} exp Q[t, s, a]``, with ``V[H] = 0`` and ``V[t, s] = 0`` at terminal
  ``s``: the round is over there, so ending early earns no entropy bonus.
- ``π[t, s, a] = exp(Q[t, s, a] - V[t, s])`` over the available joint actions (Algorithm 1, step
  3); zero at terminal states, where nobody acts.
- ``D[t, s, a]``: the expected number of times the team takes ``a`` in ``s`` after ``t`` steps
  (Algorithm 1, forward pass); summed, the expected number of steps of a round.

For deterministic ``T`` (decluttering) the policy telescopes to the path distribution
``P(τ) = exp(w · f_τ) / Z`` of Ziebart et al. 2008, Eq. 1. The model is undiscounted like
Ziebart's finite-horizon paths; the planner uses ``game.gamma`` as §9.3.2 does.

Fitting maximises ``(1/N) [Σ_d g_d(w) - (l2 / 2) ||w||²]`` over the ``N`` rounds observed, with
``g_d(w) = w · f_d + V[k_d, s_{k_d}] - V[0, s_0]`` for a round of ``k_d`` steps from ``s_0`` to
``s_{k_d}`` with feature counts ``f_d``: the log-likelihood of the round's joint actions for
deterministic ``T`` (the MaxEnt dual in general). A round that ended (terminal or horizon) has
``V[k_d, s_{k_d}] = 0``; a round cut short by the caller keeps the term, so its observed prefix is
not mistaken for a whole round. The gradient is ``f̃ - Σ D · phi`` (Ziebart et al. 2008, the
gradient of the demonstration likelihood, ``f̃ - Σ_s D_s f_s``), where the forward pass starts one
unit of mass at each round's first state and removes one at each cut round's last state. The
objective is concave; ``l2`` is the precision of a Gaussian prior on ``w`` whose weight fades as
rounds accumulate, and keeps the weights finite when few rounds make the plain maximum infinite.

The maximum is found by L-BFGS (a quasi-Newton method with a line search, ``scipy.optimize``) from
``w = 0``, rather than by gradient ascent with a fixed learning rate: on decluttering the objective
is ill-conditioned, and plain ascent with ``η = 0.1`` was still 5e-4 short of the maximum after
200 steps, where L-BFGS reached it to 2e-5 in its gradient norm after 25 evaluations.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.optimize import minimize

from study.choice import tied_best
from study.game import FloatArray, ICPLGame
from study.planning import backward_induction
from study.robots.base import Decision, RoundClock, Step, check_decision_point, tie_break_rng

GRADIENT_TOLERANCE = 1e-7
"""L-BFGS stops once every component of the (per-round) gradient is this small."""

Demonstration = Sequence[Step]
"""The steps of one round in order, from its first state."""


@dataclass(frozen=True, eq=False)
class SoftSolution:
    """The soft values of a reward: ``Q[t, s, a_r, a_h]``, ``V[t, s]`` (``t ≤ H``) and ``π[t, s, a]``."""

    Q: FloatArray
    V: FloatArray
    policy: FloatArray


def expected_features(game: ICPLGame) -> FloatArray:
    """``phi[s, a_r, a_h, f] = Σ_s' T(s'|s, a) φ[s, a, s', f]``, zero from terminal states.

    Raises:
        ValueError: if the game has no ``reward_features``.
    """
    if game.reward_features is None:
        raise ValueError(f"game {game.name!r} has no reward_features for MaxEnt IRL to learn over")
    phi = np.einsum("sabt,sabtf->sabf", game.T, game.reward_features)
    phi[game.terminal] = 0.0
    return np.asarray(phi)


def soft_backward(game: ICPLGame, reward: FloatArray) -> SoftSolution:
    """The soft (log-sum-exp) finite-horizon backup over joint actions (Algorithm 1, backward pass).

    Args:
        game: the game whose ``T``, ``available_joint``, ``terminal`` and ``horizon`` are used.
        reward: ``r[s, a_r, a_h]``, the expected reward of each joint action.

    Returns:
        ``Q`` (``-inf`` where unavailable), ``V`` with ``V[H] = 0`` and ``V[t, terminal] = 0``,
        and the soft policy ``π``.
    """
    shape = game.available_joint.shape
    if reward.shape != shape:
        raise ValueError(f"reward must have shape {shape}, got {reward.shape}")
    H, S = game.horizon, game.n_states
    joint = shape[1] * shape[2]
    T = game.T.reshape(S * joint, S)
    masked = np.where(game.available_joint, reward, -np.inf).reshape(S, joint)
    Q = np.empty((H, S, joint))
    V = np.zeros((H + 1, S))
    weights = np.empty_like(Q)
    totals = np.empty((H, S, 1))
    for t in range(H - 1, -1, -1):
        np.add(masked, (T @ V[t + 1]).reshape(S, joint), out=Q[t])
        best = Q[t].max(axis=1, keepdims=True)
        np.exp(Q[t] - best, out=weights[t])
        weights[t].sum(axis=1, keepdims=True, out=totals[t])
        np.add(best, np.log(totals[t]), out=V[t, :, None])
        V[t, game.terminal] = 0.0
    policy = weights / totals
    policy[:, game.terminal] = 0.0
    return SoftSolution(Q.reshape(H, *shape), V, policy.reshape(H, *shape))


def visitation(game: ICPLGame, policy: FloatArray, sources: FloatArray) -> FloatArray:
    """The forward pass: joint-action occupancies ``D[t, s, a_r, a_h]`` (Algorithm 1, steps 4-6).

    Args:
        game: the game whose transition ``T`` moves the mass.
        policy: ``π[t, s, a_r, a_h]``, zero at terminal states (so mass stops there).
        sources: ``sources[t, s]``, mass entering in ``s`` after ``t`` steps (the initial-state
            distribution in row 0); negative mass subtracts the continuation from that point.

    Returns:
        ``D`` with ``D[t, s, a] = d_t(s) π[t, s, a]``, ``d_0 = sources[0]`` and
        ``d_{t+1}(s') = Σ_{s, a} D[t, s, a] T(s'|s, a) + sources[t + 1, s']``.
    """
    H = game.horizon
    if sources.shape != (H, game.n_states):
        raise ValueError(f"sources must have shape {(H, game.n_states)}, got {sources.shape}")
    S = game.n_states
    flat = policy.reshape(H, S, -1)
    T = game.T.reshape(-1, S)
    D = np.empty_like(flat)
    mass = sources[0]
    for t in range(H):
        D[t] = mass[:, None] * flat[t]
        if t + 1 < H:
            mass = D[t].reshape(-1) @ T + sources[t + 1]
    return D.reshape(policy.shape)


@dataclass(frozen=True, eq=False)
class DemonstrationStatistics:
    """What the MaxEnt objective needs of the observed rounds.

    Attributes:
        counts: ``Σ_d f_d``, the summed empirical feature counts ``φ[s_t, a_t, s_{t+1}]``.
        sources: ``+1`` at ``(0, s_0)`` of every round, ``-1`` at ``(k, s_k)`` of every round cut
            short after ``k < H`` steps in a non-terminal state.
        n_rounds: ``N``, the number of non-empty rounds.
    """

    counts: FloatArray
    sources: FloatArray
    n_rounds: int

    @cached_property
    def key(self) -> bytes:
        """The statistics as bytes: rounds with the same key have the same objective, hence the same fit."""
        return self.counts.tobytes() + self.sources.tobytes() + self.n_rounds.to_bytes(8, "little")


def demonstration_statistics(game: ICPLGame, rounds: Sequence[Demonstration]) -> DemonstrationStatistics:
    """Empirical feature counts and forward-pass sources of the observed rounds; empty rounds are skipped."""
    features = game.reward_features
    if features is None:
        raise ValueError(f"game {game.name!r} has no reward_features for MaxEnt IRL to learn over")
    counts = np.zeros(features.shape[-1])
    sources = np.zeros((game.horizon, game.n_states))
    n_rounds = 0
    for steps in rounds:
        if not steps:
            continue
        if len(steps) > game.horizon:
            raise ValueError(f"a round has {len(steps)} steps, more than the horizon of {game.horizon}")
        n_rounds += 1
        sources[0, steps[0].state] += 1.0
        for step in steps:
            counts += features[step.state, step.robot_action, step.human_action, step.next_state]
        last, k = steps[-1].next_state, len(steps)
        if k < game.horizon and not game.terminal[last]:
            sources[k, last] -= 1.0
    return DemonstrationStatistics(counts, sources, n_rounds)


def objective(
    game: ICPLGame, phi: FloatArray, stats: DemonstrationStatistics, weights: FloatArray, *, l2: float
) -> tuple[float, FloatArray]:
    """The regularised MaxEnt objective per round and its gradient ``(f̃ - Σ D · phi - l2 w) / N``.

    Args:
        game: the game.
        phi: ``expected_features(game)``.
        stats: ``demonstration_statistics`` of the observed rounds (``n_rounds > 0``).
        weights: ``w``.
        l2: the prior precision.
    """
    if stats.n_rounds == 0:
        raise ValueError("the objective needs at least one observed round")
    solution = soft_backward(game, phi @ weights)
    V = solution.V[: game.horizon]
    value = float(weights @ stats.counts - np.sum(stats.sources * V) - 0.5 * l2 * weights @ weights)
    D = visitation(game, solution.policy, stats.sources)
    expected = D.sum(axis=0).reshape(-1) @ phi.reshape(-1, phi.shape[-1])
    gradient = stats.counts - expected - l2 * weights
    return value / stats.n_rounds, gradient / stats.n_rounds


def fit_weights(
    game: ICPLGame,
    rounds: Sequence[Demonstration],
    *,
    iterations: int,
    l2: float,
) -> FloatArray:
    """The weights ``maximise`` finds for the observed ``rounds``; zero when no round has a step."""
    return maximise(game, demonstration_statistics(game, rounds), iterations=iterations, l2=l2)


def maximise(game: ICPLGame, stats: DemonstrationStatistics, *, iterations: int, l2: float) -> FloatArray:
    """Maximise the MaxEnt objective by L-BFGS from ``w = 0``, for at most ``iterations`` iterations.

    Starting from zero every time makes the weights a function of the statistics alone; with no
    observed round they stay zero. Each iteration's line search only accepts a step that raises
    the objective, so more iterations never give a worse fit.
    """
    check_parameters(iterations, l2)
    phi = expected_features(game)
    start = np.zeros(phi.shape[-1])
    if stats.n_rounds == 0:
        return start

    def loss(weights: FloatArray) -> tuple[float, FloatArray]:
        value, gradient = objective(game, phi, stats, weights, l2=l2)
        return -value, -gradient

    result = minimize(
        loss,
        start,
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": iterations, "gtol": GRADIENT_TOLERANCE, "ftol": 1e-14},
    )
    return np.asarray(result.x, dtype=float)


def check_parameters(iterations: int, l2: float) -> None:
    """Raise ``ValueError`` unless ``iterations ≥ 1`` is an integer and ``l2 ≥ 0`` is finite."""
    if isinstance(iterations, bool) or not isinstance(iterations, int | np.integer) or iterations < 1:
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    if not (l2 >= 0 and np.isfinite(l2)):
        raise ValueError(f"l2 must be finite and non-negative, got {l2}")


def structure_key(game: ICPLGame) -> bytes:
    """A digest of all that MaxEnt reads of a game; games with the same digest are one game to it.

    MaxEnt reads ``T``, ``reward_features``, the action sets, the terminal states, the horizon
    and ``γ``, never the rewards (``R_task``, ``R_robot``, ``R_human``) nor the initial state
    (each round's first state is in its statistics). So the configurations of one layout, which
    differ only in their rewards, are the same game to MaxEnt: the same rounds give them the same
    fit and the same plan, to the bit.
    """
    digest = hashlib.sha256()
    arrays = (game.T, game.reward_features, game.available_robot, game.available_human, game.terminal)
    for array in arrays:
        data = np.ascontiguousarray(array)
        digest.update(f"{data.dtype.str}{data.shape};".encode())
        digest.update(data.tobytes())
    digest.update(f"{game.horizon};{game.gamma!r}".encode())
    return digest.digest()


@dataclass(frozen=True, eq=False)
class MaxEntFits:
    """The weights fitted to observed rounds and the plans for them, memoised.

    A fit is a function of the game's ``structure_key``, ``iterations``, ``l2`` and the rounds'
    ``DemonstrationStatistics`` alone (``maximise`` starts from zero), and a plan of the structure
    and the weights alone, so the MaxEnt learners of every game with the structure of ``game``
    may share one ``MaxEntFits``: games that observe rounds with the same statistics then fit
    them once, and a server that replays the same steps refits nothing.
    """

    game: ICPLGame
    iterations: int = 100
    l2: float = 0.1
    _weights: dict[bytes, FloatArray] = field(default_factory=dict, repr=False)
    _plans: dict[bytes, tuple[FloatArray, FloatArray]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        check_parameters(self.iterations, self.l2)

    @cached_property
    def phi(self) -> FloatArray:
        """``phi[s, a_r, a_h, f]``, the expected features of every joint action."""
        return expected_features(self.game)

    @cached_property
    def structure(self) -> bytes:
        """``structure_key(game)``: the games these fits serve."""
        return structure_key(self.game)

    def reward(self, weights: FloatArray) -> FloatArray:
        """The learned expected reward ``Σ_s' T f = phi · w`` as ``[s, a_r, a_h]``."""
        return np.asarray(self.phi @ weights)

    def weights(self, rounds: Sequence[Demonstration]) -> FloatArray:
        """``fit_weights`` of ``rounds``, read-only."""
        stats = demonstration_statistics(self.game, rounds)
        weights = self._weights.get(stats.key)
        if weights is None:
            weights = maximise(self.game, stats, iterations=self.iterations, l2=self.l2)
            weights.setflags(write=False)
            self._weights[stats.key] = weights
        return weights

    def plan(self, weights: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The planner's ``Q[t, s, a_r, a_h]`` and the soft policy for the reward ``phi · w``."""
        key = weights.tobytes()
        plan = self._plans.get(key)
        if plan is None:
            reward = self.reward(weights)
            plan = (
                backward_induction(self.game, reward, gamma=self.game.gamma),
                soft_backward(self.game, reward).policy,
            )
            self._plans[key] = plan
        return plan


@dataclass(frozen=True, eq=False)
class MaxEntFitStore:
    """One ``MaxEntFits`` per game structure (``structure_key``), ``iterations`` and ``l2``.

    A simulation keeps one store for the configurations it plays in one process: their games
    share a structure when they share a layout, so a round sequence that two configurations'
    MaxEnt robots both observe is fitted once.
    """

    _fits: dict[tuple[bytes, int, float], MaxEntFits] = field(default_factory=dict, repr=False)

    def fits(self, game: ICPLGame, *, iterations: int = 100, l2: float = 0.1) -> MaxEntFits:
        """The fits serving ``game`` with these settings: a stored one if its structure is the same."""
        check_parameters(iterations, l2)
        key = (structure_key(game), iterations, l2)
        fits = self._fits.get(key)
        if fits is None:
            fits = self._fits[key] = MaxEntFits(game, iterations, l2)
        return fits


@dataclass(frozen=True, eq=False)
class MaxEntState:
    """The MaxEnt robot's state: where it is, what it saw, and the weights fitted to it.

    Attributes:
        clock: the round and step the robot is at.
        rounds: the observed steps of every round so far, the current one last.
        weights: ``w`` of the learned reward ``f = w · φ``, fitted to the rounds that ended.
    """

    clock: RoundClock
    rounds: tuple[tuple[Step, ...], ...]
    weights: FloatArray


@dataclass(frozen=True, eq=False)
class MaxEntLearner:
    """The MaxEnt IRL baseline robot (§5 "Baselines"; §9.3.2, item 4).

    It refits ``w`` from zero on all rounds so far whenever a round ends (memoised per statistics
    of the observed rounds, so replaying the same steps costs no refit): in ``observe`` when the
    step reaches a terminal state or the horizon, or in ``start_round`` when the previous round
    was cut short (its observed prefix then counts as such). Within a round the weights are
    fixed, so a decision costs two backward passes and replaying the observed steps refits
    once per round. Before any round has ended ``w = 0``: every available robot action scores
    0, and the robot picks uniformly among them by its tie-breaking generator (No-Op included),
    which is why MaxEnt starts low (§6: "it relies on successful demonstrations").

    Args:
        game: the ICPL game; it must have ``reward_features``.
        iterations: the most L-BFGS iterations per fit (there is no learning rate: the line
            search sets each step). Fits on decluttering converged (``GRADIENT_TOLERANCE``) in
            about 25 objective evaluations, at about 1 ms each; 100 is a safe ceiling.
        l2: the precision of the Gaussian prior on ``w`` (0 for none). One round rarely has a
            finite maximum-likelihood ``w``; the default 0.1 (prior s.d. about 3, the scale of a
            per-object reward) keeps the fit finite and fast to converge, and its weight falls
            as ``1/N`` with the rounds observed.
        seed: seeds the tie-breaking among equally scored actions.
        name: how the robot is labelled in results.
        fits: the memo of fits and plans, a new one by default; one shared with the robots of
            games of the same ``structure_key`` (``MaxEntFitStore``) changes only the time taken.
    """

    game: ICPLGame
    iterations: int = 100
    l2: float = 0.1
    seed: int = 0
    name: str = "MaxEnt"
    fits: MaxEntFits | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_parameters(self.iterations, self.l2)
        if self.seed < 0:
            raise ValueError(f"seed must be non-negative, got {self.seed}")
        expected_features(self.game)
        if self.fits is None:
            object.__setattr__(self, "fits", MaxEntFits(self.game, self.iterations, self.l2))
        elif (self.fits.iterations, self.fits.l2) != (self.iterations, self.l2) or (
            self.fits.game is not self.game and self.fits.structure != structure_key(self.game)
        ):
            raise ValueError("the given fits were made for another game, iterations or l2")

    @property
    def _memo(self) -> MaxEntFits:
        assert self.fits is not None
        return self.fits

    @property
    def phi(self) -> FloatArray:
        """``phi[s, a_r, a_h, f]``, the expected features of every joint action."""
        return self._memo.phi

    def reward(self, weights: FloatArray) -> FloatArray:
        """The learned expected reward ``Σ_s' T f = phi · w`` as ``[s, a_r, a_h]``."""
        return self._memo.reward(weights)

    def initial_state(self) -> MaxEntState:
        """No rounds and ``w = 0``, before the first round."""
        weights = np.zeros(self.phi.shape[-1])
        weights.setflags(write=False)
        return MaxEntState(RoundClock(), (), weights)

    def start_round(self, state: MaxEntState) -> MaxEntState:
        """Open a new round, first refitting if the previous one was cut short."""
        weights = state.weights
        if state.rounds and state.rounds[-1] and not self._ended(state.rounds[-1]):
            weights = self._fit(state.rounds)
        return MaxEntState(state.clock.next_round(), (*state.rounds, ()), weights)

    def observe(self, state: MaxEntState, step: Step) -> MaxEntState:
        """Record the joint step; refit on all rounds so far if it ends the round."""
        if state.clock.round_index < 0:
            raise ValueError("start_round must be called before observe")
        self._check_step(state.rounds[-1], step)
        current = (*state.rounds[-1], step)
        rounds = (*state.rounds[:-1], current)
        weights = self._fit(rounds) if self._ended(current) else state.weights
        return MaxEntState(state.clock.next_step(), rounds, weights)

    def decide(self, state: MaxEntState, s: int) -> Decision:
        """``a_r = argmax_{a_r} Σ_{a_h} Q(s, a_r, a_h; f)`` (§9.3.2, item 4), ties broken by the clock.

        ``predicted_human`` is the human marginal ``Σ_{a_r} π[t, s, a_r, a_h]`` of the model's
        soft joint policy. Even at ``w = 0`` it is not uniform: MaxEnt spreads probability over
        whole rounds, so actions that keep more of the round open get more of it.
        """
        game = self.game
        clock = state.clock
        check_decision_point(game, clock, s)
        Q_all, soft_policy = self._plan(state.weights)
        Q = Q_all[clock.step_index, s]
        summed = np.where(game.available_human[s], Q, 0.0).sum(axis=1)
        scores = np.where(game.available_robot[s], summed, -np.inf)
        best = tied_best(scores)
        action = int(best[0] if best.size == 1 else tie_break_rng(self.seed, clock).choice(best))
        soft = soft_policy[clock.step_index, s]
        return Decision(action=action, scores=scores, predicted_human=soft.sum(axis=0))

    def _plan(self, weights: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The planner's ``Q[t, s, a_r, a_h]`` and the soft policy for ``weights``, memoised per weights."""
        return self._memo.plan(weights)

    def _fit(self, rounds: Sequence[Demonstration]) -> FloatArray:
        """Fit ``w`` to ``rounds``, memoised: a server that replays the same steps refits nothing."""
        return self._memo.weights(rounds)

    def _ended(self, steps: Demonstration) -> bool:
        return len(steps) >= self.game.horizon or bool(self.game.terminal[steps[-1].next_state])

    def _check_step(self, steps: Demonstration, step: Step) -> None:
        game = self.game
        game.check_state(step.state)
        game.check_state(step.next_state)
        if steps and self._ended(steps):
            raise ValueError("the round has ended; call start_round before observing more steps")
        if steps and step.state != steps[-1].next_state:
            raise ValueError(f"step from state {step.state} does not follow state {steps[-1].next_state}")
        if not (
            0 <= step.robot_action < game.n_robot_actions
            and 0 <= step.human_action < game.n_human_actions
            and game.available_joint[step.state, step.robot_action, step.human_action]
        ):
            joint = (step.robot_action, step.human_action)
            raise ValueError(f"joint action {joint} is not available in state {step.state}")
        if game.T[step.state, step.robot_action, step.human_action, step.next_state] <= 0:
            raise ValueError(f"step {step} is impossible under the game's transition T")


def maxent(
    game: ICPLGame,
    *,
    iterations: int = 100,
    l2: float = 0.1,
    seed: int = 0,
    fits: MaxEntFits | None = None,
) -> MaxEntLearner:
    """The MaxEnt IRL baseline robot; ``fits`` of a game of the same ``structure_key`` may be shared."""
    return MaxEntLearner(game, iterations, l2, seed, "MaxEnt", fits)
