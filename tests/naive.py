"""Deliberately naive reference implementations of the paper's equations, for the science tests.

Each function is a plain loop over the definition as the paper (or ``docs/science.md``) writes it,
one number at a time, with Python floats and ``math``: no vectorised code of ``study/`` is called,
only a game's raw arrays (``T``, the three reward arrays, the availability masks, ``terminal``,
``horizon``, ``gamma`` and ``composite_weights``) are read. Where ``study/`` has a choice to make
(ties within ``TIE``, a single hypothesis), the reference makes it from the text, independently.
Slow on purpose; the tests call it on small games.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

TIE = 1e-9
"""Two values this close count as tied (the tolerance ``docs/science.md`` names)."""

NEG_INF = float("-inf")


def states(game):
    return range(game.T.shape[0])


def robot_actions(game, s):
    return [a for a in range(game.T.shape[1]) if game.available_robot[s, a]]


def human_actions(game, s):
    return [a for a in range(game.T.shape[2]) if game.available_human[s, a]]


def successors(game, s, a_r, a_h):
    return [(s2, float(game.T[s, a_r, a_h, s2])) for s2 in states(game) if game.T[s, a_r, a_h, s2] > 0]


# -- the game (section 3) -------------------------------------------------------------------------


def composite(game, theta, s, a_r, a_h, s2):
    """``C = w_T R_task + w_r R_robot + w_h R_θh`` of one transition (section 3)."""
    w_task, w_robot, w_human = game.composite_weights
    return (
        w_task * float(game.R_task[s, a_r, a_h, s2])
        + w_robot * float(game.R_robot[s, a_r, a_h, s2])
        + w_human * float(game.R_human[theta, s, a_r, a_h, s2])
    )


def expected_composite(game, theta, s, a_r, a_h):
    """``Σ_s' T(s'|s, a_r, a_h) C_θ(s, a_r, a_h, s')``."""
    return sum(p * composite(game, theta, s, a_r, a_h, s2) for s2, p in successors(game, s, a_r, a_h))


def belief_reward(game, belief, s, a_r, a_h):
    """Eq. 5's reward: ``Σ_θ b(θ) Σ_s' T R_θ``."""
    return sum(b * expected_composite(game, q, s, a_r, a_h) for q, b in enumerate(belief))


def q_values(game, reward, gamma):
    """Finite-horizon ``Q[t][s][(a_r, a_h)]`` for ``reward(s, a_r, a_h)`` (Eq. 5, Algorithms 2 and 5).

    ``t`` steps of the round have been taken, ``horizon - t`` remain. The round is over at a
    terminal state (its value is 0) and after ``horizon`` steps.
    """
    H = game.horizon
    V = {s: 0.0 for s in states(game)}
    Q = [None] * H
    for t in reversed(range(H)):
        Qt = {}
        for s in states(game):
            Qt[s] = {}
            for a_r in robot_actions(game, s):
                for a_h in human_actions(game, s):
                    future = sum(p * V[s2] for s2, p in successors(game, s, a_r, a_h))
                    Qt[s][(a_r, a_h)] = reward(s, a_r, a_h) + gamma * future
        V = {s: 0.0 if game.terminal[s] else max(Qt[s].values()) for s in states(game)}
        Q[t] = Qt
    return Q


def optimum(game, theta):
    """The best undiscounted return of a round with ``θ^h`` known (section 5's denominator)."""
    Q = q_values(game, lambda s, a_r, a_h: expected_composite(game, theta, s, a_r, a_h), 1.0)
    return max(Q[0][game.initial_state].values())


def fraction_of_optimal(team_return, best, offset=0.0):
    """``max(0, R + c) / (R* + c)``."""
    return max(0.0, team_return + offset) / (best + offset)


# -- BIRL (Algorithm 1, Eqs. 1-3) -------------------------------------------------------------------


def best_case(game, theta, s, a_h):
    """Eq. 2: ``max_{a_r} Σ_s' T(s'|s, a_r, a_h) C_θ(s, a_r, a_h, s')`` over available ``a_r``."""
    return max(expected_composite(game, theta, s, a_r, a_h) for a_r in robot_actions(game, s))


def potential(game, lam, theta, s, a_h):
    """Algorithm 1, line 3: ``λ`` if ``a_h`` attains the best best-case reward, else ``1 - λ``."""
    best = max(best_case(game, theta, s, b) for b in human_actions(game, s))
    return lam if best_case(game, theta, s, a_h) >= best - TIE else 1.0 - lam


def update(belief, potentials, beta):
    """Algorithm 1, lines 4-6: ``b(θ) ∝ exp(β r(θ)) b_0(θ)``."""
    weights = [b * math.exp(beta * r) for b, r in zip(belief, potentials, strict=True)]
    total = sum(weights)
    return [w / total for w in weights]


def observe(game, lam, beta, belief, s, a_h):
    """The belief after the human takes ``a_h`` in ``s``."""
    return update(belief, [potential(game, lam, q, s, a_h) for q in range(len(belief))], beta)


def predicted(game, lam, beta, theta, s):
    """Algorithm 1, line 8: ``π̂_h(a_h | s; θ) ∝ exp(β r(s, a_h | θ))`` over available actions."""
    weights = {a: math.exp(beta * potential(game, lam, theta, s, a)) for a in human_actions(game, s)}
    total = sum(weights.values())
    return {a: w / total for a, w in weights.items()}


def mixture(game, lam, beta, belief, s):
    """Algorithm 1, line 9: ``π̂_h(a_h | s) = Σ_θ b(θ) π̂_h(a_h | s; θ)``."""
    out = dict.fromkeys(human_actions(game, s), 0.0)
    for q, b in enumerate(belief):
        for a, p in predicted(game, lam, beta, q, s).items():
            out[a] += b * p
    return out


def entropy(belief):
    """Shannon entropy in units of ``log |Θ^h|`` (0 for a single hypothesis)."""
    if len(belief) == 1:
        return 0.0
    return -sum(p * math.log(p) for p in belief if p > 0) / math.log(len(belief))


# -- BaISL (Eqs. 6-9) ----------------------------------------------------------------------------------


def best_case_entropy(game, lam, beta, belief, s2):
    """Eq. 7: ``min_{a_h'} H(b | (s', a_h'))`` over the human's actions available in ``s'``."""
    return min(entropy(observe(game, lam, beta, belief, s2, a)) for a in human_actions(game, s2))


def information_gain(game, lam, beta, belief, s, a_r):
    """Eq. 6 and ``I = H(b) - E[H(b | s, a_r)]`` under the mixture policy."""
    policy = mixture(game, lam, beta, belief, s)
    expected = 0.0
    for a_h, p_h in policy.items():
        for s2, p in successors(game, s, a_r, a_h):
            expected += p * p_h * best_case_entropy(game, lam, beta, belief, s2)
    return entropy(belief) - expected


def alpha(game, lam, beta, belief, s):
    """Eq. 9 as the text reads it: 1 while the top-belief hypotheses share no most likely action."""
    top_value = max(belief)
    top = [q for q, b in enumerate(belief) if math.log(b) >= math.log(top_value) - TIE]
    shared = None
    for q in top:
        policy = predicted(game, lam, beta, q, s)
        most = max(policy.values())
        best = {a for a, p in policy.items() if p >= most - 1e-12}
        shared = best if shared is None else shared & best
    return 0.0 if shared else 1.0


def bayesian_scores(game, lam, beta, weight, belief, t, s):
    """Eq. 4 (``weight = 0``) or Eq. 8 for every robot action, with ``Q`` read at step ``t``.

    Returns ``(scores, reward_scores)``: ``scores[a_r]`` with the boost ``w α I``, and the Eq. 4
    part alone; ``-inf`` for unavailable actions.
    """
    Q = q_values(game, lambda x, a_r, a_h: belief_reward(game, belief, x, a_r, a_h), game.gamma)[t][s]
    policy = mixture(game, lam, beta, belief, s)
    on = alpha(game, lam, beta, belief, s) if weight > 0 else 0.0
    scores, reward_scores = [], []
    for a_r in range(game.T.shape[1]):
        if not game.available_robot[s, a_r]:
            scores.append(NEG_INF)
            reward_scores.append(NEG_INF)
            continue
        value = sum(p * Q[(a_r, a_h)] for a_h, p in policy.items() if p > 0)
        boost = weight * on * information_gain(game, lam, beta, belief, s, a_r) if weight > 0 else 0.0
        reward_scores.append(value)
        scores.append(value + boost)
    return scores, reward_scores


def tied_best(scores: Sequence[float]) -> list[int]:
    best = max(scores)
    return [a for a, v in enumerate(scores) if v >= best - TIE]


# -- simulated humans (§9.3.1) ---------------------------------------------------------------------------


def choices(game, s, may_noop):
    """The actions a simulated human considers: No-Op only when nothing else is left, unless ``may_noop``."""
    available = human_actions(game, s)
    others = [a for a in available if a != game.human_noop]
    return available if may_noop or not others else others


def boltzmann(values, beta):
    """``π(a) ∝ exp(β v(a))``; with ``β = inf`` uniform over the actions within ``TIE`` of the best."""
    best = max(values.values())
    if math.isinf(beta):
        top = [a for a, v in values.items() if v >= best - TIE]
        return {a: (1.0 / len(top) if a in top else 0.0) for a in values}
    weights = {a: math.exp(beta * (v - best)) for a, v in values.items()}
    total = sum(weights.values())
    return {a: w / total for a, w in weights.items()}


def optimistic_policy(game, theta, beta, may_noop, s):
    """The optimistic human: Boltzmann on the best-case reward (Eq. 2) under the true ``θ^h``."""
    return boltzmann({a: best_case(game, theta, s, a) for a in choices(game, s, may_noop)}, beta)


def expected_policy(game, theta, beta, may_noop, s):
    """The expected-reward human: Boltzmann on the mean over available robot actions of ``E_T[C]``."""
    robots = robot_actions(game, s)
    values = {
        a_h: sum(expected_composite(game, theta, s, a_r, a_h) for a_r in robots) / len(robots)
        for a_h in choices(game, s, may_noop)
    }
    return boltzmann(values, beta)


# -- the pragmatic-pedagogic solution (§9.3.1 item 3) ------------------------------------------------


def _softmax(values, beta):
    best = max(values.values())
    weights = {a: math.exp(beta * (v - best)) for a, v in values.items()}
    total = sum(weights.values())
    return {a: w / total for a, w in weights.items()}


def human_model(game, Q_theta, s, beta, model):
    """``π_h(a_h | ·, a_r)`` for each robot action from ``Q_theta[(a_r, a_h)]``: the two readings.

    ``conditioned``: a softmax of ``Q(a_r, ·)`` for each ``a_r``. ``marginal``: one softmax of the
    mean of ``Q`` over the available robot actions, the same for every ``a_r``.
    """
    robots, humans = robot_actions(game, s), human_actions(game, s)
    if model == "conditioned":
        return {a_r: _softmax({a_h: Q_theta[(a_r, a_h)] for a_h in humans}, beta) for a_r in robots}
    mean = {a_h: sum(Q_theta[(a_r, a_h)] for a_r in robots) / len(robots) for a_h in humans}
    marginal = _softmax(mean, beta)
    return dict.fromkeys(robots, marginal)


def literal_q(game, theta):
    """The full-information joint ``Q*_θ[t][s][(a_r, a_h)]`` with the game's ``γ``."""
    return q_values(game, lambda s, a_r, a_h: expected_composite(game, theta, s, a_r, a_h), game.gamma)


def pedagogic_node(game, beta, t, s, belief, model="conditioned", learn=True, literal=None, depth=None):
    """The recursion of §9.3.1 item 3 at node ``(t, s, b)``, written out with no sharing.

    Returns ``(Q, policy, scores, value)``: ``Q[θ][(a_r, a_h)]``, ``policy[θ][a_r][a_h]``,
    ``scores[a_r]`` (``Σ_θ b Σ_{a_h} π_h Q``; ``-inf`` where unavailable) and ``value[θ]``
    (the robot's best response uniform over its tied best actions). The child belief follows
    the literal model ``L ∝ exp(β Q*_θ)`` read by ``model``, or stays put when ``learn`` is false
    or, with a ``depth``, once ``depth`` levels of the tree have been walked.
    """
    n = len(belief)
    if literal is None:
        literal = [literal_q(game, q) for q in range(n)]
    robots, humans = robot_actions(game, s), human_actions(game, s)
    Q = [{} for _ in range(n)]
    for a_r in robots:
        for a_h in humans:
            if t + 1 < game.horizon:
                if learn and (depth is None or depth > 0):
                    likelihood = [
                        human_model(game, literal[q][t][s], s, beta, model)[a_r][a_h] for q in range(n)
                    ]
                    child = [b * lik for b, lik in zip(belief, likelihood, strict=True)]
                    total = sum(child)
                    child = [c / total for c in child]
                else:
                    child = list(belief)
            for q in range(n):
                Q[q][(a_r, a_h)] = expected_composite(game, q, s, a_r, a_h)
            if t + 1 >= game.horizon:
                continue
            for s2, p in successors(game, s, a_r, a_h):
                if game.terminal[s2]:
                    continue
                below = None if depth is None else depth - 1
                _, _, _, value = pedagogic_node(game, beta, t + 1, s2, child, model, learn, literal, below)
                for q in range(n):
                    Q[q][(a_r, a_h)] += game.gamma * p * value[q]
    policy = [human_model(game, Q[q], s, beta, model) for q in range(n)]
    expected = {
        a_r: [sum(policy[q][a_r][a_h] * Q[q][(a_r, a_h)] for a_h in humans) for q in range(n)]
        for a_r in robots
    }
    scores = [
        sum(belief[q] * expected[a_r][q] for q in range(n)) if a_r in expected else NEG_INF
        for a_r in range(game.T.shape[1])
    ]
    best = tied_best(scores)
    value = [sum(expected[a_r][q] for a_r in best) / len(best) for q in range(n)]
    return Q, policy, scores, value


# -- MaxEnt IRL (§9.3.2 item 4) -------------------------------------------------------------------------


def soft_values(game, reward):
    """Ziebart's soft backward pass: ``Q[t][s][a]``, ``V[t][s]`` (``t ≤ H``) and ``π[t][s][a]``."""
    H = game.horizon
    V = [dict.fromkeys(states(game), 0.0) for _ in range(H + 1)]
    Q = [dict() for _ in range(H)]
    policy = [dict() for _ in range(H)]
    for t in reversed(range(H)):
        for s in states(game):
            Q[t][s] = {
                (a_r, a_h): reward(s, a_r, a_h)
                + sum(p * V[t + 1][s2] for s2, p in successors(game, s, a_r, a_h))
                for a_r in robot_actions(game, s)
                for a_h in human_actions(game, s)
            }
            log_total = math.log(sum(math.exp(q) for q in Q[t][s].values()))
            V[t][s] = 0.0 if game.terminal[s] else log_total
            policy[t][s] = {
                a: 0.0 if game.terminal[s] else math.exp(q - log_total) for a, q in Q[t][s].items()
            }
    return Q, V, policy


def maxent_scores(game, reward, t, s):
    """``Σ_{a_h} Q(s, a_r, a_h; f)`` per robot action, with the planner's ``Q`` at step ``t``."""
    Q = q_values(game, reward, game.gamma)[t][s]
    return [
        sum(Q[(a_r, a_h)] for a_h in human_actions(game, s)) if game.available_robot[s, a_r] else NEG_INF
        for a_r in range(game.T.shape[1])
    ]
