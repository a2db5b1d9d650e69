"""Robot partners and simulated humans by name: the one mapping the simulations and the server use."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

from study.game import ICPLGame
from study.humans import Human, expected_reward_human, optimistic_human, pedagogic_human
from study.robots.bapl import bapl
from study.robots.base import Robot
from study.robots.bayesian import baisl, bal
from study.robots.maxent import maxent
from study.robots.pragped import pragped
from study.robots.wait import always_wait

RobotFactory = Callable[..., Robot[Any]]
HumanFactory = Callable[..., Human[Any]]

ROBOTS: dict[str, RobotFactory] = {
    "bal": bal,
    "baisl": baisl,
    "pragped": pragped,
    "maxent": maxent,
    "bapl": bapl,
    "wait": always_wait,
}
"""Robot name -> factory ``(game, *, seed, **parameters) -> Robot``.

A factory that takes ``rounds`` plans over the rounds after the current one; ``make_robot`` gives
it the interaction's length."""

HUMANS: dict[str, HumanFactory] = {
    "optimistic": optimistic_human,
    "expected": expected_reward_human,
    "pedagogic": pedagogic_human,
}
"""Human model name -> factory ``(game, theta, *, beta, may_noop, **parameters) -> Human``.

The pedagogic human takes ``solution=`` (share the Prag-Ped robot's, so both reuse one cache),
or ``model_beta`` and ``lookahead``."""


def make_robot(
    name: str, game: ICPLGame, *, seed: int = 0, interaction_rounds: int | None = None, **parameters: Any
) -> Robot[Any]:
    """Build the robot called ``name``; ``ValueError`` for an unknown name or parameter.

    ``interaction_rounds`` is how many rounds the interaction lasts (``None``: not known); it goes
    to the robots whose factory takes ``rounds``, which is never one of a robot's own ``parameters``.
    """
    try:
        factory = ROBOTS[name]
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; choose one of {sorted(ROBOTS)}") from None
    if "rounds" in parameters:
        raise ValueError(
            "'rounds' is the interaction's length, set by the run or the study, not a robot parameter"
        )
    if interaction_rounds is not None and "rounds" in inspect.signature(factory).parameters:
        parameters = {**parameters, "rounds": interaction_rounds}
    try:
        return factory(game, seed=seed, **parameters)
    except TypeError as error:
        raise ValueError(f"bad parameters for robot {name!r}: {error}") from None


def make_human(
    name: str,
    game: ICPLGame,
    theta: int,
    *,
    beta: float = float("inf"),
    may_noop: bool = True,
    **parameters: Any,
) -> Human[Any]:
    """Build the simulated human called ``name``; ``ValueError`` for an unknown name or parameter."""
    try:
        factory = HUMANS[name]
    except KeyError:
        raise ValueError(f"unknown human model {name!r}; choose one of {sorted(HUMANS)}") from None
    try:
        return factory(game, theta, beta=beta, may_noop=may_noop, **parameters)
    except TypeError as error:
        raise ValueError(f"bad parameters for human model {name!r}: {error}") from None
