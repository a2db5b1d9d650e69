"""Hypothesis strategies for random decluttering games."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import strategies as st

from study.domains.decluttering import (
    PRESETS,
    DeclutterConfig,
    ObjectType,
    declutter_game,
    distinct_permutations,
)
from study.game import ICPLGame


@st.composite
def declutter_cases(draw: st.DrawFn, max_types: int = 3, max_count: int = 2, horizon: int | None = None):
    """(game, config, types, preset) for a random small decluttering game."""
    n_types = draw(st.integers(1, max_types))
    types = tuple(
        ObjectType(f"type{k}", heavy=draw(st.booleans()), fragile=draw(st.booleans())) for k in range(n_types)
    )
    counts = tuple(draw(st.integers(0, max_count)) for _ in range(n_types))
    values = st.floats(1.0, 10.0, allow_nan=False, width=32)
    human = tuple(float(draw(values)) for _ in range(n_types))
    robot = tuple(draw(st.permutations(human)))
    preset = PRESETS[draw(st.sampled_from(sorted(PRESETS)))]
    preset = dataclasses.replace(preset, contested=draw(st.sampled_from(["human", "robot"])))
    if horizon is not None:
        preset = dataclasses.replace(preset, horizon=horizon)
    config = DeclutterConfig(human, robot, counts, distinct_permutations(human))
    game: ICPLGame = declutter_game(config, preset=preset, types=types)
    return game, config, types, preset


def random_belief(rng: np.random.Generator, n: int) -> np.ndarray:
    b = rng.dirichlet(np.ones(n))
    return np.log(b)
