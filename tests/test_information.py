"""BaISL's information gain and its switch (Eqs. 6, 7, 9) against the naive definitions and by hand."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from study.birl import potentials, predicted_policy
from study.domains.space_fortress import figure_11_game
from study.information import best_case_entropy, information_gain, information_switch
from tests import naive
from tests.strategies import games

LAMBDAS = st.sampled_from([0.6, 0.9])
BETAS = st.sampled_from([1.0, 5.0])
AB, PB, WAIT, PS, SH = range(5)


def binary_entropy(p):
    return -(p * math.log(p) + (1 - p) * math.log(1 - p)) / math.log(2)


@given(games(), LAMBDAS, BETAS, st.integers(0, 2**31 - 1))
def test_information_gain_matches_eqs_6_and_7(case, lam, beta, seed):
    game, _ = case
    rng = np.random.default_rng(seed)
    belief = list(rng.dirichlet(np.ones(game.n_hypotheses)))
    log_belief = np.log(belief)
    r = potentials(game, lam)
    h_next = best_case_entropy(game, log_belief, r, beta)
    for s2 in range(game.n_states):
        assert h_next[s2] == pytest.approx(naive.best_case_entropy(game, lam, beta, belief, s2), abs=1e-12)
    s = int(rng.integers(game.n_states))
    mixture = np.array(belief) @ predicted_policy(r[:, s, :], game.available_human[s], beta)
    gain = information_gain(game, s, log_belief, r, mixture, beta)
    for a_r in np.flatnonzero(game.available_robot[s]):
        assert gain[a_r] == pytest.approx(naive.information_gain(game, lam, beta, belief, s, a_r), abs=1e-12)


@given(games(), LAMBDAS, BETAS, st.integers(0, 2**31 - 1), st.booleans())
def test_the_switch_matches_the_text_of_eq_9(case, lam, beta, seed, tie):
    game, _ = case
    rng = np.random.default_rng(seed)
    belief = rng.dirichlet(np.ones(game.n_hypotheses))
    if tie and game.n_hypotheses > 1:  # two hypotheses share the top belief
        top = np.argsort(belief)[-2:]
        belief[top] = belief[top].mean()
    belief = list(belief / belief.sum())
    r = potentials(game, lam)
    for s in range(game.n_states):
        per_hypothesis = predicted_policy(r[:, s, :], game.available_human[s], beta)
        assert information_switch(np.log(belief), per_hypothesis) == naive.alpha(game, lam, beta, belief, s)


def test_the_switch_is_on_only_while_the_top_hypotheses_disagree():
    # Two hypotheses; their most likely actions are columns of a predicted policy [θ, a_h].
    disagree = np.array([[0.6, 0.3, 0.1], [0.2, 0.7, 0.1]])
    agree = np.array([[0.6, 0.3, 0.1], [0.5, 0.4, 0.1]])
    ties = np.array([[0.45, 0.45, 0.1], [0.2, 0.7, 0.1]])  # θ0's best is {0, 1}: it shares 1 with θ1
    even = np.log([0.5, 0.5])
    assert information_switch(even, disagree) == 1.0
    assert information_switch(even, agree) == 0.0
    assert information_switch(even, ties) == 0.0
    # One hypothesis ahead, however slightly, holds the maximum alone: the boost is off.
    assert information_switch(np.log([0.5 + 1e-6, 0.5 - 1e-6]), disagree) == 0.0
    # Within the tolerance of 1e-9 in log space two beliefs still tie.
    assert information_switch(np.log([0.5 + 1e-11, 0.5 - 1e-11]), disagree) == 1.0


def test_figure_11_information_gains_by_hand():
    # Two hypotheses (bait-lover, shooter-lover), a uniform belief, λ = 0.9, robot β = 1. A human
    # action that is best under one hypothesis only moves the belief to exp(0.9) : exp(0.1), that is
    # σ(0.8) = 0.690, whose entropy is 0.893 bit: the most a single observation can teach is
    # I = 1 - H(σ(0.8)) = 0.107.
    game = figure_11_game()
    s0 = game.initial_state
    r = potentials(game, 0.9)
    log_belief = np.log([0.5, 0.5])
    mixture = np.array([0.5, 0.5]) @ predicted_policy(r[:, s0, :], game.available_human[s0], 1.0)
    gain = information_gain(game, s0, log_belief, r, mixture, 1.0)
    most = 1 - binary_entropy(1 / (1 + math.exp(-0.8)))
    assert most == pytest.approx(0.1068, abs=1e-4)
    # Waiting leaves the human every choice, so whatever it does now, its next step can be as
    # informative as a step can be; so does positioning to shoot (the human can still bait).
    assert gain[WAIT] == pytest.approx(most, abs=1e-12)
    assert gain[PS] == pytest.approx(most, abs=1e-12)
    # Positioning to bait takes the bait role from a human who positions to bait at the same time:
    # after that step (probability p under the predicted policy) no human action tells the two
    # hypotheses apart, so I = (1 - p) * 0.107.
    p = mixture[PB]
    assert gain[PB] == pytest.approx((1 - p) * most, abs=1e-12)
    assert (round(gain[WAIT], 3), round(gain[PB], 3)) == (0.107, 0.066)


def test_the_switch_counts_the_tolerances_own_edge_as_a_tie():
    disagree = np.array([[0.6, 0.3, 0.1], [0.2, 0.7, 0.1]])
    # Log beliefs exactly 1e-9 apart are tied at the top: both hypotheses count, and they disagree.
    assert information_switch(np.array([0.0, -1e-9]), disagree) == 1.0
    # An action within 1e-12 of a hypothesis' most likely one is one of its most likely actions.
    edge = np.array([[0.5, 0.5 - 1e-12, 0.0], [0.1, 0.9, 0.0]])
    assert information_switch(np.log([0.5, 0.5]), edge) == 0.0
