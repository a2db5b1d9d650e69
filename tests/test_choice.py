"""The Boltzmann rule and its rational limit (the tie rule every rational agent uses), by hand and
against its definition written out naively."""

import itertools
import math

import numpy as np
import pytest

from study.choice import TIE_TOLERANCE, boltzmann, tied_best


def test_boltzmann_by_hand():
    values = np.array([1.0, 2.0, 0.0])
    available = np.array([True, True, False])
    p = boltzmann(values, available, 2.0)
    assert p.tolist() == pytest.approx([1 / (1 + np.exp(2.0)), np.exp(2.0) / (1 + np.exp(2.0)), 0.0])
    assert p.dtype == np.float64


def test_the_rational_limit_is_uniform_over_ties_within_the_tolerance_edge_included():
    values = np.array([1.0, 1.0 - 1e-9, 1.0 - 1e-6, 5.0])
    available = np.array([True, True, True, False])
    assert boltzmann(values, available, float("inf")).tolist() == [0.5, 0.5, 0.0, 0.0]
    assert tied_best(np.array([1.0, 1.0 - 1e-9, 1.0 - 1e-6])).tolist() == [0, 1]


def test_a_batch_is_normalised_along_the_last_axis():
    values = np.array([[0.0, 1.0], [3.0, 3.0]])
    p = boltzmann(values, np.ones((2, 2), dtype=bool), 1.0)
    assert np.allclose(p.sum(axis=-1), 1.0) and p[1].tolist() == [0.5, 0.5]


def naive(values, available, beta):
    """``π(a) = exp(β v_a) / Σ_{a' available} exp(β v_a')`` for one row, by a loop."""
    chosen = [a for a in range(len(values)) if available[a]]
    if math.isinf(beta):
        best = max(values[a] for a in chosen)
        ties = [a for a in chosen if values[a] >= best - TIE_TOLERANCE]
        return [1 / len(ties) if a in ties else 0.0 for a in range(len(values))]
    total = sum(math.exp(beta * values[a]) for a in chosen)
    return [math.exp(beta * values[a]) / total if available[a] else 0.0 for a in range(len(values))]


@pytest.mark.parametrize("beta", [0.5, 1.0, 5.0, math.inf])
@pytest.mark.parametrize("axis", [0, 1, 2, -1])
def test_every_row_along_any_axis_is_the_definition(beta, axis):
    rng = np.random.default_rng(int(beta * 10) if math.isfinite(beta) else 99)
    values = rng.normal(scale=3, size=(3, 4, 5))
    values[0, 0, 0] = values[0, 0, 1] = values[0, 1, 0] = 2.0  # exact ties along every axis
    available = rng.random((3, 4, 5)) < 0.7
    first = [slice(None)] * 3
    first[axis] = 0
    available[tuple(first)] = True  # something is available in every row
    policy = boltzmann(values, available, beta, axis=axis)
    moved_values, moved_available = np.moveaxis(values, axis, -1), np.moveaxis(available, axis, -1)
    moved_policy = np.moveaxis(policy, axis, -1)
    for i, j in itertools.product(range(moved_values.shape[0]), range(moved_values.shape[1])):
        expected = naive(list(moved_values[i, j]), list(moved_available[i, j]), beta)
        assert np.allclose(moved_policy[i, j], expected, rtol=1e-12, atol=0)


def test_unavailable_values_are_never_read():
    values = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    available = np.array([[True, True, False], [True, True, True]])
    poisoned = values.copy()
    poisoned[0, 2] = np.nan
    for beta in (1.0, 800.0, math.inf):
        assert np.array_equal(boltzmann(poisoned, available, beta), boltzmann(values, available, beta))
    huge = values.copy()
    huge[0, 2] = 1e6  # would overflow exp(β (v - best)) if it were read
    assert np.array_equal(boltzmann(huge, available, 1.0)[0], [1 / (1 + math.e), math.e / (1 + math.e), 0.0])


def test_a_mask_broadcasts_over_leading_axes():
    values = np.arange(12.0).reshape(3, 4)
    available = np.array([True, False, True, True])
    policy = boltzmann(values, available, 1.0)
    assert policy.shape == (3, 4) and np.all(policy[:, 1] == 0)
    assert np.allclose(policy.sum(axis=1), 1.0)


def test_values_broadcast_over_a_mask_with_more_axes():
    # One row of values for every row of a mask: each row is the Boltzmann rule over its own actions.
    values = np.array([1.0, 2.0, 0.0])
    available = np.array([[True, True, False], [True, False, True], [True, True, True]])
    for beta in (2.0, math.inf):
        policy = boltzmann(values, available, beta)
        assert policy.shape == (3, 3)
        for row, mask in zip(policy, available, strict=True):
            assert np.allclose(row, naive(list(values), list(mask), beta), rtol=1e-12, atol=0)
