"""The robots' decision time, measured as the server spends it.

For a few simulated sessions, every step's decision is recomputed through the server's own
``server.services.steps.decide``: the block's robot from ``games.robot_for`` (an empty cache
first, as a worker that has not seen the participant), its state rebuilt from the block's
completed steps (``steps.robot_state``: from the state it rebuilt for the step before, as a worker
that served that step), then its decision; each call is timed with ``time.perf_counter``. The
decision must be the one the simulation played (``RuntimeError`` otherwise: the pre-flight and the
server would disagree). This is the robot's share of a step only; the HTTP request and the database
writes come on top (``docs/scaling.md`` measures those).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass

from server.definition.schema import StudyDefinition
from server.preflight.sessions import SimulatedHuman, SimulatedParticipant, play_session, session_plans
from server.services import steps
from server.services.games import block_seed, robot_for


@dataclass(frozen=True)
class CostRow:
    """One partner's decision times over the measured steps, in milliseconds."""

    partner: str
    robot: str
    decisions: int
    mean_ms: float
    median_ms: float
    p95_ms: float
    max_ms: float


def decision_times(
    definition: StudyDefinition, participants: Sequence[SimulatedParticipant], human: SimulatedHuman
) -> dict[str, list[float]]:
    """Seconds per ``steps.decide`` call, per partner key, over the sessions of ``participants``."""
    times: dict[str, list[float]] = {}
    for participant in participants:
        plays = {p.index: p for p in play_session(definition, participant, human)}
        robot_for.cache_clear()
        for plan in session_plans(definition, participant):
            if plan.kind != "partner":
                continue
            seed = block_seed(participant.seed, plan.index)
            rows = plays[plan.index].rows
            for i, row in enumerate(rows):
                started = time.perf_counter()
                opened = steps.decide(
                    plan,
                    seed,
                    list(rows[:i]),
                    seq=row.seq,
                    round_index=row.round_index,
                    step_index=row.step_index,
                    state=row.state_before,
                )
                times.setdefault(plan.key, []).append(time.perf_counter() - started)
                if opened.step.robot_action != row.robot_action:
                    raise RuntimeError(
                        f"partner {plan.key!r}: the server's decision at step {row.seq} differs from the "
                        "simulated one"
                    )
    return times


def cost_rows(definition: StudyDefinition, times: dict[str, list[float]]) -> list[CostRow]:
    """The summary of ``decision_times`` per partner, in the study's partner order."""
    rows = []
    for partner in definition.partners:
        values = sorted(1000 * t for t in times.get(partner.key, []))
        if not values:
            continue
        rows.append(
            CostRow(
                partner=partner.key,
                robot=partner.robot,
                decisions=len(values),
                mean_ms=statistics.fmean(values),
                median_ms=statistics.median(values),
                p95_ms=values[min(len(values) - 1, round(0.95 * (len(values) - 1)))],
                max_ms=values[-1],
            )
        )
    return rows


def participants_per_core(rows: Sequence[CostRow], step_seconds: float) -> tuple[float, float]:
    """Participants one core serves at ``step_seconds`` per step: on average, and all with the slowest.

    Average: the decisions' mean time over every partner, weighted by their steps; slowest: the
    slowest partner's mean (every participant playing it at once). Robot computation only.
    """
    total = sum(r.mean_ms * r.decisions for r in rows) / sum(r.decisions for r in rows) / 1000
    slowest = max(r.mean_ms for r in rows) / 1000
    return step_seconds / total, step_seconds / slowest
