import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from study.domains.decluttering import (
    PAPER_TYPES,
    PRESETS,
    DeclutterConfig,
    ObjectType,
    declutter_game,
    dishwasher_game,
    distinct_permutations,
    sample_configuration,
)
from study.humans import expected_reward_human, optimistic_human
from study.interaction import interact
from study.robots.base import RoundClock, Step
from study.robots.bayesian import bal
from study.robots.maxent import (
    DemonstrationStatistics,
    MaxEntFits,
    MaxEntFitStore,
    demonstration_statistics,
    expected_features,
    fit_weights,
    maxent,
    maximise,
    objective,
    soft_backward,
    structure_key,
    visitation,
)
from study.robots.registry import make_robot
from tests import naive
from tests.strategies import declutter_cases, games, random_games

# Features of the paper's three types: robot removed (hf, hn, lf), human removed (hf, hn, lf), step.
HEAVY_PAIRS = ((0, 3), (1, 4))


def small_game(horizon=6, contested="robot"):
    preset = dataclasses.replace(PRESETS["paper"], horizon=horizon, contested=contested)
    values = (3.0, 5.0, 8.0)
    config = DeclutterConfig(values, (5.0, 8.0, 3.0), (1, 1, 1), distinct_permutations(values))
    return declutter_game(config, preset=preset)


def start_sources(game, n=1):
    sources = np.zeros((game.horizon, game.n_states))
    sources[0, game.initial_state] = n
    return sources


def model_counts(game, weights):
    """Expected feature counts of one round from the initial state under the soft policy of ``weights``."""
    phi = expected_features(game)
    D = visitation(game, soft_backward(game, phi @ weights).policy, start_sources(game))
    return np.einsum("tsab,sabf->f", D, phi)


def enumerate_paths(game, policy):
    """Every round the soft policy can play, by brute force: (probability, feature counts, steps)."""
    features = game.reward_features
    paths = []

    def extend(t, s, probability, counts):
        if t == game.horizon or game.terminal[s]:
            paths.append((probability, counts, t))
            return
        for a_r, a_h in zip(*np.nonzero(game.available_joint[s]), strict=True):
            for s2 in np.flatnonzero(game.T[s, a_r, a_h]):
                p = probability * policy[t, s, a_r, a_h] * game.T[s, a_r, a_h, s2]
                extend(t + 1, s2, p, counts + features[s, a_r, a_h, s2])

    extend(0, game.initial_state, 1.0, np.zeros(features.shape[-1]))
    return paths


def sample_rounds(game, policy, rng, n):
    """Joint trajectories drawn from a soft joint policy ``π[t, s, a_r, a_h]``."""
    flat = policy.reshape(game.horizon, game.n_states, -1)
    rounds = []
    for _ in range(n):
        s, steps = game.initial_state, []
        for t in range(game.horizon):
            if game.terminal[s]:
                break
            a_r, a_h = divmod(int(rng.choice(flat.shape[2], p=flat[t, s])), game.n_human_actions)
            s2 = int(rng.choice(game.n_states, p=game.T[s, a_r, a_h]))
            steps.append(Step(s, a_r, a_h, s2))
            s = s2
        rounds.append(tuple(steps))
    return rounds


def random_weights(game, rng, scale=1.0):
    return rng.normal(scale=scale, size=len(game.feature_names))


# -- the soft value function and the forward pass ---------------------------------------------------


@given(declutter_cases(horizon=4), st.integers(0, 2**31 - 1))
def test_soft_policy_is_a_distribution_over_available_joint_actions(case, seed):
    game, *_ = case
    solution = soft_backward(
        game, expected_features(game) @ random_weights(game, np.random.default_rng(seed))
    )
    live = ~game.terminal
    assert np.allclose(solution.policy.sum(axis=(2, 3))[:, live], 1.0)
    assert np.all(solution.policy[:, ~game.available_joint] == 0)
    assert np.all(solution.policy[:, game.terminal] == 0)
    assert np.all(solution.V[game.horizon] == 0) and np.all(solution.V[:, game.terminal] == 0)
    # A soft maximum is at least the hard one, and at most it plus log |A(s)|.
    best = solution.Q.max(axis=(2, 3))
    n_joint = game.available_joint.sum(axis=(1, 2))
    assert np.all(solution.V[:-1, live] >= best[:, live] - 1e-9)
    assert np.all(solution.V[:-1, live] <= best[:, live] + np.log(n_joint[live]) + 1e-9)


@given(declutter_cases(max_types=2, horizon=3), st.integers(0, 2**31 - 1))
def test_forward_pass_matches_brute_force_enumeration_of_rounds(case, seed):
    game, *_ = case
    weights = random_weights(game, np.random.default_rng(seed))
    phi = expected_features(game)
    policy = soft_backward(game, phi @ weights).policy
    D = visitation(game, policy, start_sources(game))
    paths = enumerate_paths(game, policy)
    probability = np.array([p for p, _, _ in paths])
    counts = np.array([c for _, c, _ in paths])
    steps = np.array([k for _, _, k in paths])
    assert probability.sum() == pytest.approx(1.0)
    # The occupancy measure sums to the expected number of steps taken ...
    assert D.sum() == pytest.approx(probability @ steps)
    assert np.all(D.sum(axis=(1, 2, 3)) <= 1 + 1e-12)
    # ... and its expected feature counts are those of the enumerated rounds.
    assert np.allclose(np.einsum("tsab,sabf->f", D, phi), probability @ counts)
    # Deterministic T: the policy gives the paths P(τ) ∝ exp(w · f_τ) (Ziebart et al. 2008, Eq. 1).
    log_ratio = np.log(probability[probability > 0]) - counts[probability > 0] @ weights
    assert np.ptp(log_ratio) < 1e-9


@given(games(horizon=3), st.integers(0, 2**31 - 1))
def test_soft_backward_pass_matches_the_naive_recursion(case, seed):
    game, _ = case
    reward = np.random.default_rng(seed).normal(size=game.available_joint.shape)
    solution = soft_backward(game, reward)
    Q, V, policy = naive.soft_values(game, lambda s, a_r, a_h: float(reward[s, a_r, a_h]))
    for t in range(game.horizon):
        for s in range(game.n_states):
            assert solution.V[t, s] == pytest.approx(V[t][s], abs=1e-9)
            for (a_r, a_h), q in Q[t][s].items():
                assert solution.Q[t, s, a_r, a_h] == pytest.approx(q, abs=1e-9)
                assert solution.policy[t, s, a_r, a_h] == pytest.approx(policy[t][s][(a_r, a_h)], abs=1e-12)
    assert np.all(solution.V[game.horizon] == 0)


@given(random_games(), st.integers(0, 2**31 - 1))
def test_soft_backward_pass_matches_the_naive_recursion_when_states_differ_beyond_exps_range(game, seed):
    # The start state's rewards lie 800 below the others': exp(-800) is 0 in floating point, so the
    # log-sum-exp must be taken state by state (each V is log Σ exp Q over that state's own actions).
    game = dataclasses.replace(game, horizon=1)
    offset = np.where(np.arange(game.n_states) == game.initial_state, -400.0, 400.0)
    rng = np.random.default_rng(seed)
    reward = offset[:, None, None] + rng.normal(size=game.available_joint.shape)
    solution = soft_backward(game, reward)
    Q, V, policy = naive.soft_values(game, lambda s, a_r, a_h: float(reward[s, a_r, a_h]))
    for s in range(game.n_states):
        assert solution.V[0, s] == pytest.approx(V[0][s], abs=1e-9)
        for (a_r, a_h), q in Q[0][s].items():
            assert solution.Q[0, s, a_r, a_h] == pytest.approx(q, abs=1e-9)
            assert solution.policy[0, s, a_r, a_h] == pytest.approx(policy[0][s][(a_r, a_h)], abs=1e-12)


@given(declutter_cases(max_count=2, horizon=3), st.integers(0, 2**31 - 1))
@settings(max_examples=10)
def test_every_decision_follows_the_decision_rule_with_q_read_at_its_own_step(case, seed):
    # §9.3.2 item 4: a_r = argmax Σ_{a_h} Q(s, a_r, a_h; f), Q the planner's under the learned f = w · φ.
    game, *_ = case
    robot = maxent(game, seed=seed, iterations=20)
    _, played = play(robot, game, random_human(game), rounds=2, seed=seed)
    phi = expected_features(game)
    for steps in played:
        for t, (step, decision, weights) in enumerate(steps):
            reward = phi @ weights
            scores = naive.maxent_scores(
                game, lambda s, a_r, a_h, r=reward: float(r[s, a_r, a_h]), t, step.state
            )
            assert np.allclose(decision.scores, scores, atol=1e-9)
            assert decision.action in naive.tied_best(scores)


def test_occupancy_sums_to_the_horizon_when_the_round_cannot_end_early():
    game = small_game(horizon=2)  # two heavy objects and a light one cannot all go in two steps
    D = visitation(
        game, soft_backward(game, np.zeros(game.available_joint.shape)).policy, start_sources(game)
    )
    assert D.sum() == pytest.approx(2.0)
    assert D[0].sum() == pytest.approx(1.0)


@given(st.integers(0, 2**31 - 1), st.booleans())
@settings(max_examples=15)
def test_gradient_is_the_derivative_of_the_objective(seed, cut_short):
    game = small_game(horizon=5)
    rng = np.random.default_rng(seed)
    rounds = sample_rounds(game, soft_backward(game, np.zeros(game.available_joint.shape)).policy, rng, 3)
    if cut_short and len(rounds[-1]) > 1:
        rounds[-1] = rounds[-1][:-1]
    phi = expected_features(game)
    stats = demonstration_statistics(game, rounds)
    weights = random_weights(game, rng)
    _, gradient = objective(game, phi, stats, weights, l2=0.3)
    eps = 1e-6
    for f in range(len(weights)):
        bump = np.eye(len(weights))[f] * eps
        up, _ = objective(game, phi, stats, weights + bump, l2=0.3)
        down, _ = objective(game, phi, stats, weights - bump, l2=0.3)
        assert gradient[f] == pytest.approx((up - down) / (2 * eps), abs=1e-5)


def test_the_robot_fits_with_its_own_prior_precision():
    game = dishwasher_game()
    rng = np.random.default_rng(1)
    rounds = sample_rounds(game, soft_backward(game, np.zeros(game.available_joint.shape)).policy, rng, 3)
    robot = maxent(game, l2=5.0)
    weak, strong = (fit_weights(game, rounds, iterations=robot.iterations, l2=l2) for l2 in (0.1, 5.0))
    np.testing.assert_array_equal(robot.fits.weights(rounds), strong)
    assert np.linalg.norm(strong) < np.linalg.norm(weak)  # a sharper prior pulls the weights to zero


def test_a_cut_round_counts_as_a_prefix_not_as_a_whole_round():
    game = small_game()
    s0 = game.initial_state
    noop = game.robot_noop
    stats = demonstration_statistics(game, [(Step(s0, noop, noop, s0),)])
    assert stats.sources[0, s0] == 1 and stats.sources[1, s0] == -1
    assert stats.counts[game.feature_names.index("step")] == 1
    # One observed No-Op says nothing about what follows it; as a whole round it would say "stop".
    assert model_counts(game, np.zeros(7))[-1] > 1
    phi = expected_features(game)
    _, gradient = objective(game, phi, stats, np.zeros(7), l2=0.0)
    _, as_whole = objective(
        game, phi, DemonstrationStatistics(stats.counts, start_sources(game), 1), np.zeros(7), l2=0.0
    )
    assert gradient[-1] > as_whole[-1]


# -- fitting ---------------------------------------------------------------------------------------


def test_exact_feature_expectations_recover_the_reward_up_to_its_identifiable_part():
    game = small_game()
    w_true = np.array([0.8, -0.3, 0.5, 0.2, 0.9, 1.2, -0.6])
    stats = DemonstrationStatistics(model_counts(game, w_true), start_sources(game), 1)
    w = maximise(game, stats, iterations=3000, l2=0.0)
    phi = expected_features(game)
    assert np.allclose(
        soft_backward(game, phi @ w).policy, soft_backward(game, phi @ w_true).policy, atol=1e-6
    )
    # A heavy object moves only when both agents take it: only the sum of its two weights is identified.
    for robot, human in HEAVY_PAIRS:
        assert w[robot] + w[human] == pytest.approx(w_true[robot] + w_true[human], abs=1e-5)
    assert np.allclose(w[[2, 5, 6]], w_true[[2, 5, 6]], atol=1e-5)


def test_fitted_model_matches_the_empirical_feature_expectations_of_sampled_demonstrations():
    game = small_game()
    w_true = np.array([0.8, -0.3, 0.5, 0.2, 0.9, 1.2, -0.6])
    true_policy = soft_backward(game, expected_features(game) @ w_true).policy
    rounds = sample_rounds(game, true_policy, np.random.default_rng(0), 400)
    stats = demonstration_statistics(game, rounds)
    w = fit_weights(game, rounds, iterations=3000, l2=0.0)
    # The MaxEnt fixed point: the model's expected counts are the demonstrations' mean counts.
    assert np.allclose(model_counts(game, w), stats.counts / stats.n_rounds, atol=1e-5)
    # The sample is not the truth, but the recovered soft policy is close to the true one.
    learned_policy = soft_backward(game, expected_features(game) @ w).policy
    s0 = game.initial_state
    assert 0.5 * np.abs(learned_policy[0, s0] - true_policy[0, s0]).sum() < 0.05


def test_more_iterations_never_lower_the_objective():
    game = small_game()
    rounds = sample_rounds(
        game, soft_backward(game, np.zeros(game.available_joint.shape)).policy, np.random.default_rng(1), 2
    )
    phi = expected_features(game)
    stats = demonstration_statistics(game, rounds)
    values = [
        objective(game, phi, stats, maximise(game, stats, iterations=k, l2=0.1), l2=0.1)[0]
        for k in (1, 2, 5, 20, 100)
    ]
    assert values[0] > objective(game, phi, stats, np.zeros(7), l2=0.1)[0]
    assert all(later >= earlier for earlier, later in itertools.pairwise(values))


def test_no_demonstrations_leave_the_weights_at_zero():
    game = small_game()
    assert np.all(fit_weights(game, [(), ()], iterations=5, l2=0.1) == 0)


# -- the robot -------------------------------------------------------------------------------------


def play(robot, game, human_actions, rounds, seed=0):
    """Drive a robot with a scripted human; return its final state and per round (step, decision, weights)."""
    rng = np.random.default_rng(seed)
    state, played = robot.initial_state(), []
    for _ in range(rounds):
        state = robot.start_round(state)
        s, steps = game.initial_state, []
        for _ in range(game.horizon):
            if game.terminal[s]:
                break
            decision = robot.decide(state, s)
            a_h = human_actions(s, rng)
            step = Step(s, decision.action, a_h, int(np.argmax(game.T[s, decision.action, a_h])))
            steps.append((step, decision, state.weights))
            state = robot.observe(state, step)
            s = step.next_state
        played.append(steps)
    return state, played


def random_human(game):
    return lambda s, rng: int(rng.choice(np.flatnonzero(game.available_human[s])))


def test_before_any_round_ends_the_robot_is_indifferent_among_its_available_actions():
    game = dishwasher_game()
    robot = maxent(game)
    state = robot.start_round(robot.initial_state())
    decision = robot.decide(state, game.initial_state)
    assert np.all(state.weights == 0)
    available = game.available_robot[game.initial_state]
    assert np.all(decision.scores[available] == 0) and np.all(decision.scores[~available] == -np.inf)
    assert available[decision.action]
    human = game.available_human[game.initial_state]
    assert decision.predicted_human.sum() == pytest.approx(1.0)
    assert np.all(decision.predicted_human[~human] == 0) and np.all(decision.predicted_human[human] > 0)
    # Ties are broken by the seed and the clock, so different seeds do not all play alike.
    actions = {maxent(game, seed=k).decide(state, game.initial_state).action for k in range(20)}
    assert len(actions) > 1


def test_every_round_is_played_with_the_weights_fitted_to_all_earlier_rounds():
    game = small_game()
    robot = maxent(game, iterations=50)
    state, played = play(robot, game, random_human(game), rounds=3)
    rounds = [tuple(step for step, _, _ in steps) for steps in played]
    for k, steps in enumerate(played):
        fitted = fit_weights(game, rounds[:k], iterations=50, l2=0.1)
        assert all(np.array_equal(weights, fitted) for _, _, weights in steps)
    assert np.array_equal(state.weights, fit_weights(game, rounds, iterations=50, l2=0.1))
    # All rounds so far, not only the last one (the authors' code learned from the current round only).
    only_last = fit_weights(game, rounds[-1:], iterations=50, l2=0.1)
    assert not np.allclose(state.weights, only_last)


def test_weights_are_fixed_within_a_round():
    game = small_game()
    robot = maxent(game, iterations=50)
    state = robot.start_round(robot.initial_state())
    s = game.initial_state
    noop = game.robot_noop
    after_one = robot.observe(state, Step(s, noop, noop, s))
    assert after_one.weights is state.weights
    assert after_one.rounds == ((Step(s, noop, noop, s),),)


def test_a_round_cut_short_is_fitted_as_a_prefix_when_the_next_one_starts():
    game = small_game()
    robot = maxent(game, iterations=50)
    s = game.initial_state
    noop = game.robot_noop
    state = robot.observe(robot.start_round(robot.initial_state()), Step(s, noop, noop, s))
    state = robot.start_round(state)
    assert np.array_equal(
        state.weights,
        fit_weights(game, [(Step(s, noop, noop, s),)], iterations=50, l2=0.1),
    )
    assert state.rounds[-1] == () and state.clock == RoundClock(1, 0)


@given(declutter_cases(horizon=5), st.integers(0, 2**31 - 1))
@settings(max_examples=10)
def test_replaying_the_observed_steps_rebuilds_the_state_and_the_decisions(case, seed):
    game, *_ = case
    final, played = play(
        maxent(game, seed=seed, iterations=30), game, random_human(game), rounds=3, seed=seed
    )
    again = maxent(game, seed=seed, iterations=30)
    state = again.initial_state()
    for steps in played:
        state = again.start_round(state)
        for step, decision, _ in steps:
            replayed = again.decide(state, step.state)
            assert replayed.action == decision.action
            assert np.array_equal(replayed.scores, decision.scores)
            state = again.observe(state, step)
    assert np.array_equal(state.weights, final.weights)
    assert state.rounds == final.rounds and state.clock == final.clock


def test_replaying_on_the_same_robot_reuses_its_fits():
    game = small_game()
    robot = maxent(game, seed=3, iterations=30)
    final, played = play(robot, game, random_human(game), rounds=3, seed=3)
    fits = dict(robot.fits._weights)
    state = robot.initial_state()
    for steps in played:
        state = robot.start_round(state)
        for step, _, _ in steps:
            state = robot.observe(state, step)
    assert robot.fits._weights.keys() == fits.keys()
    assert all(robot.fits._weights[k] is fits[k] for k in fits)
    assert np.array_equal(state.weights, final.weights)


def test_robots_sharing_their_fits_play_as_robots_with_their_own():
    """Fits are a function of the rounds alone: sharing them across robots and games changes nothing."""
    game = small_game()
    shared = MaxEntFits(game, iterations=30)
    for seed in range(3):
        alone, played_alone = play(
            maxent(game, seed=seed, iterations=30), game, random_human(game), rounds=3, seed=seed
        )
        together = maxent(game, seed=seed, iterations=30, fits=shared)
        final, played = play(together, game, random_human(game), rounds=3, seed=seed)
        assert [[(s, d.action) for s, d, _ in steps] for steps in played] == [
            [(s, d.action) for s, d, _ in steps] for steps in played_alone
        ]
        assert np.array_equal(final.weights, alone.weights)
    assert len(shared._weights) > 3


def test_fits_of_another_game_or_setting_are_refused():
    game = small_game()
    with pytest.raises(ValueError, match="another game, iterations or l2"):
        maxent(game, iterations=30, fits=MaxEntFits(game, iterations=31))
    with pytest.raises(ValueError, match="another game, iterations or l2"):
        maxent(game, fits=MaxEntFits(small_game(horizon=7)))
    with pytest.raises(ValueError, match="another game, iterations or l2"):
        maxent(game, fits=MaxEntFits(small_game(contested="human")))
    with pytest.raises(ValueError, match="l2"):
        MaxEntFits(game, l2=-1.0)
    with pytest.raises(ValueError, match="iterations"):
        MaxEntFitStore().fits(game, iterations=0)


def rewards_changed(game, seed):
    """A game of ``game``'s layout with other values and another initial state: what MaxEnt never reads."""
    rng = np.random.default_rng(seed)
    human, robot = tuple(rng.uniform(0, 10, 3)), tuple(rng.uniform(0, 10, 3))
    config = DeclutterConfig(human, robot, (1, 1, 1), distinct_permutations(human))
    other = declutter_game(config, preset=dataclasses.replace(PRESETS["paper"], horizon=game.horizon))
    start = int(rng.choice(np.flatnonzero(~other.terminal)))
    return dataclasses.replace(other, initial_state=start)


def test_the_structure_key_reads_what_maxent_reads_and_nothing_else():
    game = small_game()
    assert structure_key(rewards_changed(game, 1)) == structure_key(game)
    for other in (
        small_game(horizon=7),
        small_game(contested="human"),
        dataclasses.replace(game, gamma=0.9),
        dataclasses.replace(game, reward_features=game.reward_features * 2),
        dataclasses.replace(game, terminal=np.zeros_like(game.terminal)),
    ):
        assert structure_key(other) != structure_key(game)


def test_games_that_differ_only_in_rewards_share_fits_and_play_as_with_their_own():
    """The configurations of one layout are one game to MaxEnt: shared fits change no decision."""
    game = small_game()
    store = MaxEntFitStore()
    shared = store.fits(game, iterations=30)
    for seed in range(3):
        other = rewards_changed(game, seed)
        assert not np.array_equal(other.R_human, game.R_human)
        assert store.fits(other, iterations=30) is shared
        human = random_human(other)
        alone, played_alone = play(maxent(other, seed=seed, iterations=30), other, human, rounds=3, seed=seed)
        together = maxent(other, seed=seed, iterations=30, fits=shared)
        final, played = play(together, other, human, rounds=3, seed=seed)
        assert [[(s, d.action) for s, d, _ in steps] for steps in played] == [
            [(s, d.action) for s, d, _ in steps] for steps in played_alone
        ]
        assert np.array_equal(final.weights, alone.weights)
    assert store.fits(game, iterations=31) is not shared
    assert store.fits(small_game(horizon=7), iterations=30) is not shared


def test_rounds_with_the_same_statistics_are_fitted_once():
    """A fit is a function of the rounds' statistics: two orders of the same rounds fit once."""
    game = small_game()
    fits = MaxEntFits(game, iterations=30)
    _, played = play(maxent(game, iterations=30), game, random_human(game), rounds=2, seed=4)
    rounds = [tuple(step for step, _, _ in steps) for steps in played]
    assert rounds[0] != rounds[1]
    first = fits.weights(rounds)
    assert fits.weights(rounds[::-1]) is first
    assert len(fits._weights) == 1
    assert np.array_equal(first, fit_weights(game, rounds[::-1], iterations=30, l2=0.1))


def test_the_robot_never_reads_the_reward_decomposition():
    game = small_game()
    rng = np.random.default_rng(5)
    scrambled = dataclasses.replace(
        game,
        R_task=np.zeros_like(game.R_task),
        R_robot=np.zeros_like(game.R_robot),
        R_human=rng.normal(size=game.R_human.shape) * (~game.terminal)[None, :, None, None, None],
    )
    first, played = play(maxent(game, iterations=50), game, random_human(game), rounds=3, seed=2)
    second, replayed = play(
        maxent(scrambled, iterations=50), scrambled, random_human(scrambled), rounds=3, seed=2
    )
    assert np.array_equal(first.weights, second.weights)
    assert [[d.action for _, d, _ in r] for r in played] == [[d.action for _, d, _ in r] for r in replayed]


def test_a_consistent_human_choice_shapes_the_learned_weights():
    # The human takes the light object first and gets it even when the robot reaches for it too.
    game = small_game(contested="human")
    light = game.feature_names.index("robot removed light fragile")

    def human(s, rng):
        if game.available_human[s, light]:
            return light
        return int(rng.choice(np.flatnonzero(game.available_human[s])))

    state, _ = play(maxent(game), game, human, rounds=3)
    weights = dict(zip(game.feature_names, state.weights, strict=True))
    assert weights["human removed light fragile"] > weights["robot removed light fragile"]


def test_registry_builds_the_maxent_robot():
    game = small_game()
    robot = make_robot("maxent", game, seed=3, iterations=20)
    assert robot.name == "MaxEnt"
    with pytest.raises(ValueError, match="bad parameters"):
        make_robot("maxent", game, beta=2.0)


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"iterations": 0}, "iterations"),
        ({"iterations": 2.5}, "iterations"),
        ({"iterations": True}, "iterations"),
        ({"l2": -0.1}, "l2"),
        ({"l2": float("inf")}, "l2"),
        ({"seed": -1}, "seed"),
    ],
)
def test_invalid_parameters_raise(parameters, message):
    with pytest.raises(ValueError, match=message):
        maxent(small_game(), **parameters)


def test_a_game_without_reward_features_is_rejected():
    game = dataclasses.replace(small_game(), reward_features=None, feature_names=())
    with pytest.raises(ValueError, match="reward_features"):
        maxent(game)


def test_invalid_steps_and_calls_raise():
    game = small_game(horizon=3)
    robot = maxent(game, iterations=5)
    s = game.initial_state
    noop = game.robot_noop
    with pytest.raises(ValueError, match="start_round"):
        robot.decide(robot.initial_state(), s)
    with pytest.raises(ValueError, match="start_round"):
        robot.observe(robot.initial_state(), Step(s, noop, noop, s))
    state = robot.start_round(robot.initial_state())
    with pytest.raises(ValueError, match="state 99"):
        robot.decide(state, 99)
    other = int(np.flatnonzero(np.arange(game.n_states) != s)[0])
    with pytest.raises(ValueError, match="impossible"):
        robot.observe(state, Step(s, noop, noop, other))
    gone = dataclasses.replace(state, rounds=((Step(s, noop, noop, s),),))
    with pytest.raises(ValueError, match="does not follow"):
        robot.observe(gone, Step(other, noop, noop, other))
    empty = int(np.flatnonzero(game.terminal)[0])
    with pytest.raises(ValueError, match="not available"):
        robot.observe(state, Step(empty, 0, 0, empty))
    for _ in range(game.horizon):
        state = robot.observe(state, Step(s, noop, noop, s))
    with pytest.raises(ValueError, match="has ended"):
        robot.observe(state, Step(s, noop, noop, s))
    with pytest.raises(ValueError, match="past the round's horizon"):
        robot.decide(state, s)


# -- with simulated humans -------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("preset_name", ["paper", "authors-code"])
def test_maxent_starts_low_improves_and_stays_below_bal(preset_name):
    preset = PRESETS[preset_name]
    maxent_fractions, bal_fractions = [], []
    for i in range(8):
        config = sample_configuration(np.random.default_rng(i), preset)
        game = declutter_game(config, preset=preset, types=PAPER_TYPES)
        theta = config.true_hypothesis
        for make_human in (optimistic_human, expected_reward_human):
            human = make_human(game, theta, may_noop=preset.humans_may_noop)
            result = interact(
                game, theta, maxent(game, seed=i), human, rounds=6, rng=np.random.default_rng(i)
            )
            for record in result.rounds[0].steps:  # w = 0 before any round has ended
                scores = record.decision.scores
                assert np.all(scores[np.isfinite(scores)] == 0)
            maxent_fractions.append(result.fractions)
            learner = bal(
                game, beta=preset.robot_beta, learning_starts_round=preset.learning_starts_round, seed=i
            )
            bal_result = interact(game, theta, learner, human, rounds=6, rng=np.random.default_rng(i))
            bal_fractions.append(bal_result.fractions)
    maxent_mean = np.mean(maxent_fractions, axis=0)
    assert np.all((np.array(maxent_fractions) >= 0) & (np.array(maxent_fractions) <= 1 + 1e-9))
    assert maxent_mean[1:].mean() > maxent_mean[0]
    assert maxent_mean[-1] < np.mean(bal_fractions, axis=0)[-1]


def test_the_weights_are_refit_on_the_step_that_ends_a_round_at_a_terminal_state():
    game = small_game(horizon=6)
    robot = maxent(game, iterations=20)
    state = robot.start_round(robot.initial_state())
    s = game.initial_state
    # Both lift the two heavy objects, then the human takes the light one: the table is empty.
    steps = []
    for a_r, a_h in ((0, 0), (1, 1), (3, 2)):
        s2 = int(np.argmax(game.T[s, a_r, a_h]))
        steps.append(Step(s, a_r, a_h, s2))
        s = s2
    assert game.terminal[s]
    for step in steps[:-1]:
        state = robot.observe(state, step)
        assert np.all(state.weights == 0)
    state = robot.observe(state, steps[-1])
    assert np.array_equal(state.weights, fit_weights(game, [tuple(steps)], iterations=20, l2=0.1))
    assert not state.weights.flags.writeable


def test_the_predicted_human_is_the_soft_policys_human_marginal_and_actions_are_checked():
    game = small_game(horizon=3)
    robot = maxent(game, iterations=20)
    state = robot.start_round(robot.initial_state())
    s = game.initial_state
    weights = np.array([0.8, -0.3, 0.5, 0.2, 0.9, 1.2, -0.6])
    state = dataclasses.replace(state, weights=weights)
    decision = robot.decide(state, s)
    _, _, policy = naive.soft_values(
        game, lambda x, a_r, a_h: float((expected_features(game) @ weights)[x, a_r, a_h])
    )
    marginal = [
        sum(p for (a_r, a_h), p in policy[0][s].items() if a_h == b) for b in range(game.n_human_actions)
    ]
    assert np.allclose(decision.predicted_human, marginal, atol=1e-12)
    for bad in (Step(s, game.n_robot_actions, 0, s), Step(s, 0, game.n_human_actions, s)):
        with pytest.raises(ValueError, match="is not available in state"):
            robot.observe(state, bad)


def test_the_factorys_defaults_and_the_start():
    game = small_game()
    robot = maxent(game)
    assert (robot.name, robot.iterations, robot.l2, robot.seed) == ("MaxEnt", 100, 0.1, 0)
    start = robot.initial_state()
    assert np.all(start.weights == 0) and not start.weights.flags.writeable


def test_two_tied_actions_are_broken_by_the_seed_and_the_clock():
    light = ObjectType("light", heavy=False, fragile=False)
    config = DeclutterConfig((5.0,), (5.0,), (2,), ((5.0,),))
    game = declutter_game(config, preset=PRESETS["paper"], types=(light,))
    state = maxent(game).start_round(maxent(game).initial_state())
    actions = [maxent(game, seed=k).decide(state, game.initial_state).action for k in range(30)]
    assert set(actions) == {0, 1}  # w = 0: taking the object and waiting both score 0


def test_statistics_skip_empty_rounds_and_check_their_lengths():
    game = small_game(horizon=3)
    s = game.initial_state
    noop = game.robot_noop
    step = Step(s, noop, noop, s)
    stats = demonstration_statistics(game, [(), (step,), ()])
    assert stats.n_rounds == 1 and stats.counts[-1] == 1
    with pytest.raises(ValueError, match=r"^a round has 4 steps, more than the horizon of 3$"):
        demonstration_statistics(game, [(step,) * 4])


def test_the_shape_and_input_checks_say_what_was_wrong():
    game = small_game(horizon=3)
    bad = np.zeros((2, 2, 2))
    with pytest.raises(ValueError, match=r"^reward must have shape \(8, 4, 4\), got \(2, 2, 2\)$"):
        soft_backward(game, bad)
    with pytest.raises(ValueError, match=r"^sources must have shape \(3, 8\), got \(2, 2, 2\)$"):
        visitation(game, soft_backward(game, np.zeros((8, 4, 4))).policy, bad)
    with pytest.raises(ValueError, match=r"^the objective needs at least one observed round$"):
        objective(game, expected_features(game), demonstration_statistics(game, []), np.zeros(7), l2=0.1)
    plain = dataclasses.replace(game, reward_features=None, feature_names=())
    with pytest.raises(
        ValueError, match=r"^game 'decluttering' has no reward_features for MaxEnt IRL to learn over$"
    ):
        demonstration_statistics(plain, [])
    robot = maxent(game)
    state = robot.start_round(robot.initial_state())
    end = int(np.flatnonzero(game.terminal)[0])
    with pytest.raises(ValueError, match=rf"^joint action \(0, 0\) is not available in state {end}$"):
        robot.observe(state, Step(end, 0, 0, end))
