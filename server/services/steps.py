"""The step protocol's storage: opening a step with the robot's decision, and completing it.

A step row is written when the step *opens*, holding the state and the robot's action chosen
from a robot state rebuilt by replaying the block's stored steps from ``initial_state()``. The
human's action can only arrive afterwards, so the robot never reacts to it (simultaneous moves).
Completing the row with the human's action, the next state and every reward component happens
in the caller's transaction: all of it is stored or none.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.db.base import utc_now
from server.db.models import Block, Participant, StepRecord
from server.services.errors import InvalidInputError
from server.services.games import BlockPlan, robot_for
from study.game import FloatArray
from study.robots.base import Step


def _floats(values: FloatArray | None) -> list[float | None] | None:
    if values is None:
        return None
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def counts_of(plan: BlockPlan, state: int) -> list[int]:
    """The objects left of each type in game state ``state``."""
    states = plan.game.metadata["states"]
    assert isinstance(states, tuple)
    return [int(c) for c in states[state]]


def block_steps(session: Session, participant_id: int, block_index: int) -> list[StepRecord]:
    """The block's step rows in order (the last one may still be open)."""
    query = (
        select(StepRecord)
        .where(StepRecord.participant_id == participant_id, StepRecord.block_index == block_index)
        .order_by(StepRecord.seq)
    )
    return list(session.execute(query).scalars())


def latest_step(session: Session, participant_id: int) -> StepRecord | None:
    """The participant's most recent step row (open or completed)."""
    query = (
        select(StepRecord).where(StepRecord.participant_id == participant_id).order_by(StepRecord.seq.desc())
    )
    return session.execute(query.limit(1)).scalar_one_or_none()


def next_seq(session: Session, participant_id: int) -> int:
    """The sequence number the participant's next step gets."""
    last = session.execute(
        select(func.max(StepRecord.seq)).where(StepRecord.participant_id == participant_id)
    )
    value = last.scalar_one()
    return 0 if value is None else int(value) + 1


def as_step(row: StepRecord) -> Step:
    """A completed row as the ``Step`` robots observe."""
    assert row.human_action is not None and row.state_after is not None
    return Step(row.state_before, row.robot_action, row.human_action, row.state_after)


def robot_state(robot: Any, completed: list[StepRecord], round_index: int) -> Any:
    """Rebuild the robot's state at the current step by replaying the block's completed steps."""
    state = robot.initial_state()
    for r in range(round_index + 1):
        state = robot.start_round(state)
        for row in completed:
            if row.round_index == r:
                state = robot.observe(state, as_step(row))
    return state


def open_step(
    session: Session,
    participant: Participant,
    plan: BlockPlan,
    block: Block,
    round_index: int,
    step_index: int,
    state: int,
) -> StepRecord:
    """Decide the robot's action in ``state`` and store the opened step."""
    completed = [
        row for row in block_steps(session, participant.id, plan.index) if row.human_action is not None
    ]
    robot = robot_for(plan, block.robot_seed)
    decision = robot.decide(robot_state(robot, completed, round_index), state)
    row = StepRecord(
        participant_id=participant.id,
        seq=next_seq(session, participant.id),
        block_index=plan.index,
        round_index=round_index,
        step_index=step_index,
        state_before=state,
        counts_before=counts_of(plan, state),
        robot_action=int(decision.action),
        robot_scores=_floats(decision.scores) or [],
        belief=_floats(decision.belief),
        predicted_human=_floats(decision.predicted_human),
        information_gain=_floats(decision.information_gain),
        alpha=None if decision.alpha is None else float(decision.alpha),
        opened_at=utc_now(),
    )
    session.add(row)
    session.flush()
    return row


def complete_step(
    participant: Participant, plan: BlockPlan, row: StepRecord, action: int, response_time_ms: float | None
) -> None:
    """Apply the human's ``action`` to the open ``row``: next state and every reward component.

    The next state is drawn from ``T`` with a generator seeded by the participant's seed and the
    step's sequence number, so any worker computes the same outcome.
    """
    game = plan.game
    s, a_r = row.state_before, row.robot_action
    if not (0 <= action < game.n_human_actions and game.available_human[s, action]):
        raise InvalidInputError(f"action {action} is not available in this state")
    rng = np.random.default_rng([participant.seed, row.seq])
    s_next = int(rng.choice(game.n_states, p=game.T[s, a_r, action]))
    row.human_action = action
    row.state_after = s_next
    row.counts_after = counts_of(plan, s_next)
    row.reward_task = float(game.R_task[s, a_r, action, s_next])
    row.reward_robot = float(game.R_robot[s, a_r, action, s_next])
    row.reward_human = float(game.R_human[plan.theta, s, a_r, action, s_next])
    row.reward_team = float(game.composite_reward(plan.theta)[s, a_r, action, s_next])
    row.submitted_at = utc_now()
    row.response_time_ms = response_time_ms


def round_over(plan: BlockPlan, row: StepRecord) -> tuple[bool, bool]:
    """Whether the completed ``row`` ends its round, and whether the table was cleared."""
    assert row.state_after is not None
    cleared = bool(plan.game.terminal[row.state_after])
    return cleared or row.step_index + 1 >= plan.game.horizon, cleared
