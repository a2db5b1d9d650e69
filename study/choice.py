"""Boltzmann (noisily rational) choice over available options, with the rational limit."""

from __future__ import annotations

import numpy as np

from study.game import FloatArray

TIE_TOLERANCE = 1e-9
"""Values closer than this to the best one count as tied."""


def boltzmann(values: FloatArray, available: np.ndarray, beta: float) -> FloatArray:
    """``π(a) ∝ exp(β · values[a])`` over ``available`` actions along the last axis.

    ``β = inf`` is the rational limit: uniform over the actions within ``TIE_TOLERANCE`` of the
    best available value (the tie rule every rational agent here uses). Unavailable actions get
    probability zero; at least one action must be available along the last axis.
    """
    masked = np.where(available, values, -np.inf)
    best = masked.max(axis=-1, keepdims=True)
    if np.isinf(beta):
        weights = (masked >= best - TIE_TOLERANCE).astype(float)
    else:
        weights = np.exp(beta * (masked - best))
    return np.asarray(weights / weights.sum(axis=-1, keepdims=True))


def tied_best(scores: FloatArray) -> np.ndarray:
    """Indices of the entries within ``TIE_TOLERANCE`` of the maximum of a 1-d score vector."""
    return np.flatnonzero(scores >= scores.max() - TIE_TOLERANCE)
