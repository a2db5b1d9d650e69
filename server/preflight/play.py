"""What one simulated participant yields: outcomes per partner, training, and where partners disagree.

``simulate`` is the unit of work a process runs: one participant with one simulated human. Its
result is small (numbers, no games), so it crosses process boundaries cheaply.

Each participant's session is played with the human's random choices drawn independently in every
block (as a person's would be): that gives the expected outcomes, the time and the power. A
participant chosen for comparison also plays the session with common random numbers (the same
draws in every partner block, as ``icpl simulate`` gives every robot), so that the paired
difference between two partners reflects the robots rather than the draws; and on those games
disagreement is measured counterfactually: for every partner ``A`` and every other partner ``B``,
``B``'s robot (with the seed it has in this participant's session) is shown ``A``'s game step by
step, observing what happened, and at each step its decision is compared with the action ``A``
took. Two partners that would always choose alike in the same situation are the same robot on this
layout, whatever their names.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from server.definition.loader import parse_study
from server.definition.schema import StudyDefinition
from server.preflight.sessions import (
    BlockPlay,
    SimulatedHuman,
    SimulatedParticipant,
    play_session,
    session_plans,
)
from server.services import steps
from server.services.games import BlockPlan, block_seed, robot_for


@dataclass(frozen=True)
class PartnerOutcome:
    """One partner block: its place in the order and, per round, % of optimal, steps, cleared."""

    key: str
    position: int
    pct_optimal: tuple[float, ...]
    steps: tuple[int, ...]
    cleared: tuple[bool, ...]


@dataclass(frozen=True)
class TrainingOutcome:
    """One training task: the attempts it took, its steps, and whether it was cleared at all."""

    key: str
    attempts: int
    steps: int
    cleared: bool


@dataclass(frozen=True)
class Disagreement:
    """Partner ``other`` shown the game ``played`` was played with: decisions compared and differing."""

    played: str
    other: str
    decisions: int
    different: int


@dataclass(frozen=True)
class ParticipantResult:
    """Everything the pre-flight keeps of one simulated session."""

    human: SimulatedHuman
    participant: int
    row: int | None
    partners: tuple[PartnerOutcome, ...]
    training: tuple[TrainingOutcome, ...]
    common: tuple[PartnerOutcome, ...]
    disagreements: tuple[Disagreement, ...]

    @property
    def steps(self) -> int:
        """Steps of the whole session, training included."""
        return sum(t.steps for t in self.training) + sum(sum(p.steps) for p in self.partners)


def disagreement(plan: BlockPlan, seed: int, played: BlockPlay) -> tuple[int, int]:
    """``(decisions, different)``: ``plan``'s robot replayed along the block ``played``."""
    robot = robot_for(plan, seed)
    state = robot.initial_state()
    current = -1
    different = 0
    for row in played.rows:
        while current < row.round_index:
            state = robot.start_round(state)
            current += 1
        if robot.decide(state, row.state_before).action != row.robot_action:
            different += 1
        state = robot.observe(state, steps.as_step(row))
    return len(played.rows), different


def simulate(
    source: str, participant: SimulatedParticipant, human: SimulatedHuman, *, compare: bool
) -> ParticipantResult:
    """Play the session with ``human``; with ``compare``, again with common draws, comparing every pair."""
    definition = study_definition(source)
    plays = play_session(definition, participant, human)
    plans = {plan.key: plan for plan in session_plans(definition, participant)}
    partners = [p for p in plays if p.kind == "partner"]
    common = (
        [p for p in play_session(definition, participant, human, common=True) if p.kind == "partner"]
        if compare
        else []
    )
    disagreements = []
    for played in common:
        for other in common:
            if other.key == played.key:
                continue
            plan = plans[other.key]
            decisions, different = disagreement(plan, block_seed(participant.seed, plan.index), played)
            disagreements.append(Disagreement(played.key, other.key, decisions, different))
    return ParticipantResult(
        human=human,
        participant=participant.index,
        row=participant.row,
        partners=tuple(_outcome(p) for p in partners),
        common=tuple(_outcome(p) for p in common),
        training=tuple(
            TrainingOutcome(p.key, len(p.rounds), len(p.rows), not p.capped)
            for p in plays
            if p.kind == "training"
        ),
        disagreements=tuple(disagreements),
    )


def _outcome(play: BlockPlay) -> PartnerOutcome:
    return PartnerOutcome(
        play.key,
        play.position or 0,
        tuple(r.pct_optimal for r in play.rounds),
        tuple(r.steps for r in play.rounds),
        tuple(r.cleared for r in play.rounds),
    )


@lru_cache(maxsize=4)
def study_definition(source: str) -> StudyDefinition:
    """The study of ``source``, parsed once per process (every task of a worker shares it)."""
    return parse_study(source, "study under check").definition
