"""How a bot answers the Likert survey after a partner: a seeded model with known effects.

A bot's answer to item ``i`` about partner ``p`` (on a ``1..K`` scale) is

    latent(p) = 1 + (K - 1) * (w * f_p + (1 - w) / 2) + shift(p) + u
    answer_i  = clip(round(latent(p) + e_i), 1, K)

where ``f_p`` is the team's % of optimal (as a fraction, floored at 0) in the partner's last
round, ``w`` the weight of that performance (``w = 0``: the answers centre on the scale's middle
whatever the game), ``shift(p)`` the points added for the partner with key ``p`` (the planted
liking of a robot), ``u ~ N(0, trait_sd)`` the participant's own leniency, drawn once per bot and
shared by every item and partner (what makes the items of a scale agree, i.e. Cronbach's alpha),
and ``e_i ~ N(0, noise_sd)`` independent per item and partner. So a planted difference between
two partners is ``shift(p) - shift(q)`` points on the latent scale plus whatever their
performance differs by (times ``w``), and none lies between two partners with equal shifts and
equal robots.

The default model (``w = 1``, no shift, no trait, ``noise_sd = 0.6``) answers as the bots always
have: by the last round's score alone. The page never names the partner's algorithm (the
participant sees its look only), so a bot with shifts asks the experimenter's session view
(``GET /api/experimenter/participants/{public_id}``, with the credential it joined with) which
partner a block was: the simulated person "likes a robot", which a person would show through its
behaviour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LikertModel:
    """The answer model above; ``ValueError`` for weights, spreads or shifts out of range."""

    shifts: tuple[tuple[str, float], ...] = ()
    """Points added to the latent score per partner key (partners not listed: 0)."""
    performance: float = 1.0
    """``w``: the weight of the last round's % of optimal, in ``[0, 1]``."""
    trait_sd: float = 0.0
    """Standard deviation of the participant's leniency ``u`` (scale points)."""
    noise_sd: float = 0.6
    """Standard deviation of the per-item noise ``e`` (scale points)."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.performance <= 1.0:
            raise ValueError(f"performance must lie in [0, 1], got {self.performance}")
        for name, value in (("trait_sd", self.trait_sd), ("noise_sd", self.noise_sd)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        keys = [key for key, _ in self.shifts]
        if len(set(keys)) != len(keys):
            raise ValueError(f"a partner is shifted twice: {keys}")
        for key, points in self.shifts:
            if not math.isfinite(points):
                raise ValueError(f"the shift of partner {key!r} must be finite, got {points}")

    def shift(self, partner: str) -> float:
        """``shift(p)``: the planted points of partner ``partner``."""
        return dict(self.shifts).get(partner, 0.0)

    def trait(self, rng: np.random.Generator) -> float:
        """``u``: a participant's leniency, drawn from ``rng`` (0 without drawing when ``trait_sd`` is 0)."""
        return float(rng.normal(0.0, self.trait_sd)) if self.trait_sd > 0 else 0.0

    def latent(self, scale: int, fraction: float, partner: str, trait: float) -> float:
        """``latent(p)`` on a ``1..scale`` item."""
        return (
            1
            + (scale - 1) * (self.performance * fraction + (1 - self.performance) / 2)
            + (self.shift(partner) + trait)
        )

    def answer(self, scale: int, latent: float, rng: np.random.Generator) -> int:
        """``answer_i``: the latent score with this item's noise (one draw of ``rng``), rounded, clipped."""
        return int(np.clip(round(latent + rng.normal(0, self.noise_sd)), 1, scale))
