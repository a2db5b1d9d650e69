"""The Boltzmann rule and its rational limit (the tie rule every rational agent uses)."""

import numpy as np
import pytest

from study.choice import boltzmann, tied_best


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
