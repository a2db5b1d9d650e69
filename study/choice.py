"""Boltzmann (noisily rational) choice over available options, with the rational limit."""

from __future__ import annotations

import numpy as np

from study.game import FloatArray

TIE_TOLERANCE = 1e-9
"""Values closer than this to the best one count as tied."""


def boltzmann(values: FloatArray, available: np.ndarray, beta: float, *, axis: int = -1) -> FloatArray:
    """``π(a) ∝ exp(β · values[a])`` over ``available`` actions along ``axis`` (the last by default).

    ``β = inf`` is the rational limit: uniform over the actions within ``TIE_TOLERANCE`` of the
    best available value (the tie rule every rational agent here uses). Unavailable actions get
    probability zero, and their values are never read; at least one action must be available
    along ``axis``.
    """
    shape = np.broadcast_shapes(np.shape(values), np.shape(available))
    if np.shape(values) != shape:
        values = np.broadcast_to(values, shape)
    best = np.max(values, axis=axis, keepdims=True, where=available, initial=-np.inf)
    if np.isinf(beta):
        weights = (available & (values >= best - TIE_TOLERANCE)).astype(float)
    else:
        weights = np.exp(beta * (values - best), out=np.zeros(shape), where=available)
    return np.asarray(weights / weights.sum(axis=axis, keepdims=True))


def tied_best(scores: FloatArray) -> np.ndarray:
    """Indices of the entries within ``TIE_TOLERANCE`` of the maximum of a 1-d score vector."""
    return np.flatnonzero(scores >= scores.max() - TIE_TOLERANCE)
