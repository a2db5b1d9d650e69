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


@st.composite
def random_games(draw: st.DrawFn, max_states: int = 4, max_actions: int = 3, max_hypotheses: int = 3):
    """A small ICPL game with arbitrary arrays: stochastic transitions, masks, integer rewards.

    Unlike the decluttering games, transitions may have several successors, rewards any sign (integers,
    so that ties happen) and any action may be unavailable. The last state is terminal and absorbing;
    every state keeps at least one action per agent. ``robot_noop``/``human_noop`` are action 0,
    available everywhere.
    """
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    S = draw(st.integers(2, max_states))
    A_r, A_h = draw(st.integers(1, max_actions)), draw(st.integers(1, max_actions))
    n_theta = draw(st.integers(1, max_hypotheses))
    terminal = np.zeros(S, dtype=bool)
    terminal[-1] = True
    available_robot = rng.random((S, A_r)) < 0.7
    available_human = rng.random((S, A_h)) < 0.7
    available_robot[:, 0] = available_human[:, 0] = True
    T = rng.dirichlet(np.ones(S), size=(S, A_r, A_h)) * (rng.random((S, A_r, A_h, S)) < 0.6)
    T[..., -1] += 1e-3  # every row can reach the terminal state
    T /= T.sum(axis=-1, keepdims=True)
    T[-1] = 0.0
    T[-1, :, :, -1] = 1.0
    live = (~terminal)[:, None, None, None]
    R_task = rng.integers(-3, 4, size=T.shape) * live
    R_robot = rng.integers(-3, 4, size=T.shape) * live
    R_human = rng.integers(-3, 4, size=(n_theta, *T.shape)) * live[None]
    return ICPLGame(
        name="random",
        T=T,
        R_task=R_task.astype(float),
        R_robot=R_robot.astype(float),
        R_human=R_human.astype(float),
        available_robot=available_robot,
        available_human=available_human,
        terminal=terminal,
        initial_state=0,
        horizon=draw(st.integers(1, 3)),
        robot_actions=tuple(f"r{a}" for a in range(A_r)),
        human_actions=tuple(f"h{a}" for a in range(A_h)),
        state_names=tuple(f"s{s}" for s in range(S)),
        hypothesis_names=tuple(f"θ{q}" for q in range(n_theta)),
        gamma=draw(st.sampled_from([1.0, 0.9])),
        composite_weights=draw(st.sampled_from([(1.0, 1.0, 1.0), (0.5, 2.0, 1.5)])),
        robot_noop=0,
        human_noop=0,
    )


@st.composite
def games(draw: st.DrawFn, horizon: int | None = None, **sizes: int):
    """``(game, θ)``: a decluttering game (its true hypothesis) or an arbitrary one (any hypothesis)."""
    if draw(st.booleans()):
        game, config, _, _ = draw(declutter_cases(horizon=horizon))
        return game, config.true_hypothesis
    game = draw(random_games(**sizes))
    if horizon is not None:
        game = dataclasses.replace(game, horizon=horizon)
    return game, draw(st.integers(0, game.n_hypotheses - 1))


def one_step_game(human_rewards: list[float], robot_actions: int = 1) -> ICPLGame:
    """One state, then the end: each human action ``a`` pays ``human_rewards[a]`` whatever the robot does."""
    A_h = len(human_rewards)
    T = np.zeros((2, robot_actions, A_h, 2))
    T[:, :, :, 1] = 1.0
    R_task = np.zeros_like(T)
    R_task[0, :, :, 1] = np.array(human_rewards)[None, :]
    return ICPLGame(
        name="one step",
        T=T,
        R_task=R_task,
        R_robot=np.zeros_like(T),
        R_human=np.zeros((1, *T.shape)),
        available_robot=np.ones((2, robot_actions), dtype=bool),
        available_human=np.ones((2, A_h), dtype=bool),
        terminal=np.array([False, True]),
        initial_state=0,
        horizon=1,
        robot_actions=tuple(f"r{a}" for a in range(robot_actions)),
        human_actions=tuple(f"h{a}" for a in range(A_h)),
        state_names=("start", "end"),
        hypothesis_names=("θ",),
    )
