"""Speed-ups change no decision: games replayed against outputs recorded from the code before them.

``recorded_decisions.json`` holds whole games (decluttering, both presets, a few layouts and
seeds) of Prag-Ped, MaxEnt, BaL and BaISL with the optimistic and pedagogic humans, under both
readings of Prag-Ped's human model and at robot β 1 and 5, as the code played them when the file
was recorded: every joint step, the robot's action, scores, belief and
predicted human policy, the information gain and α where the robot has them, and the human's
policy at every step. Steps and actions must match exactly; the numbers to ``RTOL``/``ATOL``, so
that a re-ordered sum may differ in its last bits but no reading of an equation may change.

Record again (only when a change of behaviour is intended, and say so in the commit):
``.venv/bin/python -m tests.robots.test_recorded_decisions``.
"""

from __future__ import annotations

import json
import math
import pathlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from study.domains.decluttering import PRESETS, declutter_game, sample_configuration
from study.experiments import (
    get_experiment,
    human_parameters,
    robot_parameters,
    settings_for,
    shared_parameters,
)
from study.interaction import interact
from study.robots.registry import make_human, make_robot

FIXTURE = pathlib.Path(__file__).with_name("recorded_decisions.json")
DIGITS = 12
"""Significant digits recorded."""
RTOL = 1e-9
ATOL = 1e-9
INF = math.inf

CASES: tuple[tuple[str, tuple[int, ...], int, int], ...] = (
    ("paper", (1, 1, 1), 6, 0),
    ("paper", (1, 2, 2), 3, 0),
    ("paper", (1, 2, 2), 3, 1),
    ("authors-code", (1, 2, 2), 3, 2),
)
"""``(preset, layout, rounds, seed)``: the seed draws the configuration and the game's randomness."""

PAIRINGS: tuple[tuple[str, str, float, float, str], ...] = (
    ("bal", "optimistic", 1.0, 1.0, "conditioned"),
    ("baisl", "optimistic", 1.0, 1.0, "conditioned"),
    ("maxent", "optimistic", 1.0, 1.0, "conditioned"),
    ("pragped", "optimistic", 1.0, 1.0, "conditioned"),
    ("pragped", "pedagogic", 1.0, 1.0, "conditioned"),
    ("pragped", "pedagogic", INF, 1.0, "conditioned"),
    ("bal", "pedagogic", 1.0, 1.0, "conditioned"),
)
"""``(robot, human, human β, robot β, pedagogic_model)``, played in every case; the robot β is also
the pedagogic human's model β."""

OTHER_READINGS: tuple[tuple[str, str, float, float, str], ...] = (
    ("pragped", "optimistic", 1.0, 1.0, "marginal"),
    ("pragped", "pedagogic", 1.0, 1.0, "marginal"),
    ("pragped", "pedagogic", INF, 1.0, "marginal"),
    ("baisl", "pedagogic", 1.0, 5.0, "marginal"),
    ("pragped", "pedagogic", 1.0, 5.0, "conditioned"),
    ("maxent", "pedagogic", 1.0, 5.0, "conditioned"),
)
"""The marginal reading of Prag-Ped (its robot and its human) and robot β 5, played in two cases."""


def _vector(values: Any) -> list[float | None] | None:
    """A JSON list; ``None`` for a missing array and for ``-inf`` (an unavailable action)."""
    if values is None:
        return None
    return [
        None if not np.isfinite(v) else float(f"{v:.{DIGITS}g}")
        for v in np.asarray(values, dtype=float).ravel()
    ]


def _key(
    preset: str,
    layout: tuple[int, ...],
    seed: int,
    robot: str,
    human: str,
    beta: float,
    robot_beta: float,
    model: str,
) -> str:
    where = f"{preset} {','.join(map(str, layout))} seed {seed}"
    return f"{where}: {robot} (beta {robot_beta:g}) with {human} human (beta {beta:g}), {model}"


@dataclass
class RecordingHuman:
    """Delegates to a simulated human and keeps the policy it gave at every step."""

    human: Any
    policies: list[Any] = field(default_factory=list)

    @property
    def name(self) -> str:
        return str(self.human.name)

    def initial_state(self) -> Any:
        return self.human.initial_state()

    def start_round(self, state: Any) -> Any:
        return self.human.start_round(state)

    def policy(self, state: Any, s: int) -> Any:
        self.policies.append(self.human.policy(state, s))
        return self.policies[-1]

    def observe(self, state: Any, step: Any) -> Any:
        return self.human.observe(state, step)


def play(
    preset_name: str,
    layout: tuple[int, ...],
    rounds: int,
    seed: int,
    robot_name: str,
    human_name: str,
    beta: float,
    robot_beta: float,
    model: str,
) -> list[dict[str, Any]]:
    """One game built as the simulations build it (``study.experiments``), every step written down."""
    preset = PRESETS[preset_name]
    config = sample_configuration(np.random.default_rng(seed), preset, layout)
    game = declutter_game(config, preset=preset)
    theta = config.true_hypothesis
    settings = settings_for(
        get_experiment("figures2-3"),
        preset=preset_name,
        robots=(robot_name,),
        humans=(human_name,),
        counts=layout,
        robot_betas=(robot_beta,),
        pedagogic_model=model,
    )
    shared = shared_parameters(game, settings, robot_beta)
    parameters = robot_parameters(robot_name, settings, 0.9, robot_beta, shared)
    robot = make_robot(robot_name, game, seed=seed, interaction_rounds=rounds, **parameters)
    parameters = human_parameters(human_name, settings, robot_beta, shared)
    human = RecordingHuman(
        make_human(human_name, game, theta, beta=beta, may_noop=preset.humans_may_noop, **parameters)
    )
    result = interact(game, theta, robot, human, rounds=rounds, rng=np.random.default_rng(seed))
    records = [(i, record) for i, played in enumerate(result.rounds) for record in played.steps]
    assert len(records) == len(human.policies)
    return [
        {
            "round": i,
            "step": [
                record.step.state,
                record.step.robot_action,
                record.step.human_action,
                record.step.next_state,
            ],
            "action": record.decision.action,
            "scores": _vector(record.decision.scores),
            "belief": _vector(record.decision.belief),
            "predicted_human": _vector(record.decision.predicted_human),
            "information_gain": _vector(record.decision.information_gain),
            "alpha": None if record.decision.alpha is None else float(f"{record.decision.alpha:.{DIGITS}g}"),
            "human_policy": _vector(policy),
        }
        for (i, record), policy in zip(records, human.policies, strict=True)
    ]


GAMES = [(case, pairing) for case in CASES for pairing in PAIRINGS] + [
    (case, pairing) for case in CASES[1::2] for pairing in OTHER_READINGS
]


def record() -> dict[str, Any]:
    """Every game of ``GAMES`` as played now, each stored as one list per field."""
    games = {
        _key(preset, layout, seed, *pairing): play(preset, layout, rounds, seed, *pairing)
        for (preset, layout, rounds, seed), pairing in GAMES
    }
    return {key: {name: [step[name] for step in steps] for name in steps[0]} for key, steps in games.items()}


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    """The recorded games, one dictionary per step again."""
    games = json.loads(FIXTURE.read_text())
    return {
        key: [dict(zip(game, values, strict=True)) for values in zip(*game.values(), strict=True)]
        for key, game in games.items()
    }


def _same(now: Any, then: Any) -> bool:
    if then is None or now is None:
        return now is then
    if isinstance(then, list):
        a = np.array([np.nan if v is None else v for v in now], dtype=float)
        b = np.array([np.nan if v is None else v for v in then], dtype=float)
        return a.shape == b.shape and bool(np.allclose(a, b, rtol=RTOL, atol=ATOL, equal_nan=True))
    return bool(np.isclose(now, then, rtol=RTOL, atol=ATOL))


@pytest.mark.parametrize(("case", "pairing"), GAMES, ids=[_key(c[0], c[1], c[3], *p) for c, p in GAMES])
def test_game_is_played_as_recorded(recorded, case, pairing):
    preset, layout, rounds, seed = case
    then = recorded[_key(preset, layout, seed, *pairing)]
    now = play(preset, layout, rounds, seed, *pairing)
    assert [(s["round"], s["step"], s["action"]) for s in now] == [
        (s["round"], s["step"], s["action"]) for s in then
    ]
    for i, (step_now, step_then) in enumerate(zip(now, then, strict=True)):
        for field_name in (
            "scores",
            "belief",
            "predicted_human",
            "information_gain",
            "alpha",
            "human_policy",
        ):
            assert _same(step_now[field_name], step_then[field_name]), (
                f"step {i} {field_name}: {step_now[field_name]} recorded as {step_then[field_name]}"
            )


def test_the_recording_covers_every_step_kind(recorded):
    """The games exercise both readings, information gain, confident beliefs and unavailable actions."""
    steps = [step for game in recorded.values() for step in game]
    assert len(recorded) == len(GAMES)
    assert {game[4] for _, game in GAMES} == {"conditioned", "marginal"}
    assert any(step["information_gain"] is not None for step in steps)
    assert any(max(step["belief"] or [0]) > 0.9 for step in steps)
    assert any(None in step["scores"] for step in steps)


if __name__ == "__main__":
    FIXTURE.write_text(json.dumps(record(), separators=(",", ":")) + "\n")
    print(f"wrote {FIXTURE}")
