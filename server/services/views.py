"""What the participant's page shows, built from the stored rows (``server.schemas``)."""

from __future__ import annotations

from sqlalchemy.orm import Session

from server.schemas import (
    ActionView,
    CompletionView,
    LikertItemView,
    ObjectTypeView,
    ParticipantView,
    ProgressView,
    QuestionnaireView,
    QuestionView,
    RewardsView,
    RulesView,
    StepResultView,
    StudyView,
    SurveyView,
    TaskView,
)
from server.services import steps
from server.services.context import ParticipantContext
from server.services.games import BlockPlan
from study.domains.decluttering import get_preset


def step_result(plan: BlockPlan, row: steps.Played) -> StepResultView:
    """A completed step as the participant sees it."""
    assert row.human_action is not None and row.state_after is not None
    over, cleared = steps.round_over(plan, row)
    rewards = RewardsView(
        task=row.reward_task or 0.0,
        robot=row.reward_robot or 0.0,
        human=row.reward_human or 0.0,
        team=row.reward_team or 0.0,
    )
    return StepResultView(
        seq=row.seq,
        block=row.block_index,
        round=row.round_index,
        step=row.step_index,
        counts_before=steps.counts_of(plan, row.state_before),
        counts_after=steps.counts_of(plan, row.state_after),
        robot_action=row.robot_action,
        human_action=row.human_action,
        rewards=rewards,
        round_over=over,
        cleared=cleared,
    )


def _task(session: Session, ctx: ParticipantContext, rows: list[steps.Played] | None) -> TaskView:
    participant = ctx.participant
    plan = ctx.plans[participant.block_index]
    if rows is None:
        rows = steps.block_steps(session, participant.id, plan.index)
    current = rows[-1]
    done = [row for row in rows if row.human_action is not None]
    definition = ctx.study.definition
    values = (
        (definition.training[plan.index].human_values, definition.training[plan.index].robot_values)
        if plan.kind == "training"
        else (participant.human_values, participant.robot_values)
    )
    game = plan.game
    start = steps.counts_of(plan, game.initial_state)
    remaining = steps.counts_of(plan, current.state_before)
    types = [
        ObjectTypeView(
            index=k,
            name=spec.name,
            heavy=spec.heavy,
            fragile=spec.fragile,
            color=spec.color,
            your_reward=float(values[0][k]),
            robot_reward=float(values[1][k]),
            start=start[k],
            remaining=remaining[k],
        )
        for k, spec in enumerate(definition.task.object_types)
    ]
    actions = [
        ActionView(index=a, label=label, available=bool(game.available_human[current.state_before, a]))
        for a, label in enumerate(game.human_actions)
    ]
    preset = get_preset(definition.task.preset)
    rules = RulesView(
        preset=preset.name,
        per_object=preset.per_object,
        step_cost=preset.step_cost,
        contested=preset.contested,
        horizon=game.horizon,
    )
    round_scores = [
        sum(row.reward_team or 0.0 for row in done if row.round_index == r)
        for r in range(current.round_index)
    ]
    return TaskView(
        block=plan.index,
        kind=plan.kind,
        title=plan.title,
        text=plan.text,
        partner_label=plan.label,
        round=current.round_index,
        rounds=plan.rounds,
        step=current.step_index,
        horizon=game.horizon,
        open_step=current.seq,
        object_types=types,
        actions=actions,
        rules=rules,
        score=sum(row.reward_team or 0.0 for row in done if row.round_index == current.round_index),
        round_scores=round_scores,
        last_step=step_result(plan, done[-1]) if done else None,
    )


def participant_view(
    session: Session, ctx: ParticipantContext, block_rows: list[steps.Played] | None = None
) -> ParticipantView:
    """Everything the page needs for the participant's current stage.

    ``block_rows``, when the caller has them, are the current block's step rows in order.
    """
    participant = ctx.participant
    definition = ctx.study.definition
    texts = definition.texts
    partners = sum(1 for plan in ctx.plans if plan.kind == "partner")
    partner = sum(1 for plan in ctx.plans[: participant.block_index + 1] if plan.kind == "partner")
    if participant.stage in ("consent", "instructions"):
        partner = 0
    view = ParticipantView(
        public_id=participant.public_id,
        stage=participant.stage,
        study=StudyView(
            name=definition.study.name, version=definition.study.version, title=definition.study.title
        ),
        progress=ProgressView(
            block=participant.block_index, blocks=len(ctx.plans), partner=partner, partners=partners
        ),
    )
    stage = participant.stage
    if stage in ("consent", "instructions", "declined"):
        view.text = {
            "consent": texts.consent,
            "instructions": texts.instructions,
            "declined": texts.declined,
        }[stage]
    elif stage in ("training", "play"):
        view.task = _task(session, ctx, block_rows)
    elif stage == "survey":
        plan = ctx.plans[participant.block_index]
        items = [
            LikertItemView(key=i.key, text=i.text, scale=i.scale, anchors=i.anchors)
            for i in definition.survey
        ]
        view.survey = SurveyView(block=plan.index, partner_label=plan.label, text=texts.survey, items=items)
    elif stage == "questionnaire":
        items_q = [
            QuestionView(**item.model_dump(include=set(QuestionView.model_fields)))
            for item in definition.questionnaire
        ]
        view.questionnaire = QuestionnaireView(text=texts.questionnaire, items=items_q)
    elif stage == "complete":
        url = definition.completion.redirect_url
        view.completion = CompletionView(
            text=texts.completion,
            code=definition.completion.code,
            redirect_url=None if url is None else str(url),
        )
    return view
