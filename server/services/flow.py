"""The participant flow.

join -> consent -> instructions -> training -> partners (rounds, then
a survey each) -> questionnaire -> complete. Every transition is stored in the caller's
transaction; each call is safe to retry (a repeat of what is stored answers as before).
"""

from __future__ import annotations

import secrets

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from server.db.base import utc_now
from server.db.models import Block, Participant, StepRecord
from server.definition.loader import LoadedStudy
from server.schemas import JoinIn
from server.services import steps
from server.services.assignment import individual_rewards, partner_order
from server.services.context import ParticipantContext, plans_for, store_study, token_hash
from server.services.errors import ConflictError
from server.services.events import log_join, set_stage
from server.services.games import BlockPlan, block_seed, optimum

STAGES = ("consent", "instructions", "training", "play", "survey", "questionnaire", "complete")
"""The stages in the order a participant passes them (``declined`` ends the flow early)."""


def join(session: Session, study: LoadedStudy, request: JoinIn) -> tuple[str, ParticipantContext]:
    """A new participant (or, for a known PROLIFIC_PID and STUDY_ID, the same one under a new token).

    Joining again with the same recruitment identifiers continues the same participant (the old
    link stops working), so a lost reply or a second click does not create a duplicate. The
    token is returned once; only its hash is stored.
    """
    store_study(session, study)
    token = secrets.token_urlsafe(24)
    if request.prolific_pid is not None:
        known = session.execute(
            select(Participant)
            .where(
                Participant.study_hash == study.hash,
                Participant.prolific_pid == request.prolific_pid,
                Participant.study_id == request.study_id,
            )
            .with_for_update()
        ).scalar_one_or_none()
        if known is not None:
            known.token_hash = token_hash(token)
            known.active_at = utc_now()
            return token, ParticipantContext(known, study, plans_for(known, study))
    seed = secrets.randbits(62)
    human, robot = individual_rewards(study.definition, seed)
    row, order = partner_order(study.definition, session, study.hash, np.random.default_rng(seed))
    participant = Participant(
        token_hash=token_hash(token),
        public_id=secrets.token_hex(8),
        study_hash=study.hash,
        is_bot=request.bot,
        prolific_pid=request.prolific_pid,
        study_id=request.study_id,
        session_id=request.session_id,
        seed=seed,
        square_row=row,
        partner_order=order,
        human_values=list(human),
        robot_values=list(robot),
        stage="consent",
        block_index=0,
        created_at=utc_now(),
        active_at=utc_now(),
    )
    session.add(participant)
    session.flush()
    log_join(session, participant)
    return token, ParticipantContext(participant, study, plans_for(participant, study))


def _reached(participant: Participant, stage: str) -> bool:
    return participant.stage != "declined" and STAGES.index(participant.stage) >= STAGES.index(stage)


def consent(session: Session, ctx: ParticipantContext, agree: bool) -> None:
    """Record consent (on to the instructions) or its refusal (the flow ends)."""
    participant = ctx.participant
    if participant.stage == "consent":
        set_stage(session, participant, "instructions" if agree else "declined")
        participant.consented_at = utc_now() if agree else None
    elif (participant.stage == "declined") == agree:
        raise ConflictError("consent was already answered differently")


def finish_instructions(session: Session, ctx: ParticipantContext) -> None:
    """Start the first training task (or the first partner)."""
    participant = ctx.participant
    if participant.stage == "instructions":
        start_block(session, ctx, 0)
    elif not _reached(participant, "training"):
        raise ConflictError(f"the instructions are not open (stage: {participant.stage})")


def start_block(session: Session, ctx: ParticipantContext, index: int) -> None:
    """Begin block ``index`` by opening its first step, or the questionnaire after the last block."""
    participant = ctx.participant
    participant.block_index = min(index, len(ctx.plans) - 1) if ctx.plans else 0
    if index >= len(ctx.plans):
        set_stage(session, participant, "questionnaire")
        return
    plan = ctx.plans[index]
    block = Block(
        participant_id=participant.id,
        block_index=index,
        kind=plan.kind,
        partner_key=plan.key,
        robot=plan.robot,
        robot_seed=block_seed(participant.seed, index),
        optimum=optimum(plan),
        started_at=utc_now(),
    )
    session.add(block)
    session.flush()
    set_stage(session, participant, "training" if plan.kind == "training" else "play", new_block=True)
    steps.open_step(session, participant, plan, block, 0, 0, plan.game.initial_state)


def _block(session: Session, participant_id: int, index: int) -> Block:
    query = select(Block).where(Block.participant_id == participant_id, Block.block_index == index)
    return session.execute(query).scalar_one()


def submit_step(
    session: Session, ctx: ParticipantContext, seq: int, action: int, response_time_ms: float | None
) -> StepRecord:
    """Store the human's action for step ``seq`` and open what comes next.

    A repeat of a stored step with the same action returns the stored row; a different action,
    or a step that is not the open one, is a ``ConflictError``.
    """
    participant = ctx.participant
    row = session.execute(
        select(StepRecord).where(StepRecord.participant_id == participant.id, StepRecord.seq == seq)
    ).scalar_one_or_none()
    if row is None or (row.human_action is None and participant.stage not in ("training", "play")):
        latest = steps.latest_step(session, participant.id)
        open_seq = latest.seq if latest is not None and latest.human_action is None else None
        where = f"the open step is {open_seq}" if open_seq is not None else "no step is open"
        raise ConflictError(f"step {seq} is not open; {where}")
    if row.human_action is not None:
        if row.human_action != action:
            raise ConflictError(f"step {seq} was already stored with a different action")
        return row
    plan = ctx.plans[row.block_index]
    steps.complete_step(participant, plan, row, action, response_time_ms)
    _advance(session, ctx, plan, row)
    return row


def _advance(session: Session, ctx: ParticipantContext, plan: BlockPlan, row: StepRecord) -> None:
    participant = ctx.participant
    block = _block(session, participant.id, plan.index)
    over, cleared = steps.round_over(plan, row)
    if not over:
        assert row.state_after is not None
        steps.open_step(
            session, participant, plan, block, row.round_index, row.step_index + 1, row.state_after
        )
        return
    more_rounds = not cleared if plan.rounds is None else row.round_index + 1 < plan.rounds
    if more_rounds:
        steps.open_step(session, participant, plan, block, row.round_index + 1, 0, plan.game.initial_state)
        return
    block.finished_at = utc_now()
    if plan.kind == "training":
        start_block(session, ctx, plan.index + 1)
    else:
        set_stage(session, participant, "survey")
