"""``steps.outcome``: the next state follows ``T``, drawn reproducibly, and the rewards are the game's."""

from __future__ import annotations

import dataclasses

import numpy as np

from server.services.games import BlockPlan
from server.services.steps import Played, outcome
from study.domains.decluttering import (
    PRESETS,
    DeclutterConfig,
    ObjectType,
    declutter_game,
    distinct_permutations,
)

TYPES = (ObjectType("heavy", heavy=True, fragile=False), ObjectType("light", heavy=False, fragile=True))
CONFIG = DeclutterConfig((2.0, 5.0), (5.0, 2.0), (1, 2), distinct_permutations((2.0, 5.0)))
GAME = declutter_game(CONFIG, preset=PRESETS["paper"], types=TYPES)


def _plan(game: object) -> BlockPlan:
    return BlockPlan(0, "partner", "p", "P", "P", "", "bal", (), 1, game, 0)  # type: ignore[arg-type]


def _joint_actions(game):
    s = game.initial_state
    return [(s, a_r, a_h) for a_r, a_h in zip(*np.nonzero(game.available_joint[s]), strict=True)]


def test_a_certain_transition_gives_its_state_and_the_games_rewards():
    plan = _plan(GAME)
    for s, a_r, a_h in _joint_actions(GAME):
        done = outcome(plan, 7, Played(3, 0, 0, 0, s, int(a_r)), int(a_h))
        s_next = int(GAME.T[s, a_r, a_h].argmax())
        assert done.state_after == s_next
        assert done.reward_task == GAME.R_task[s, a_r, a_h, s_next]
        assert done.reward_human == GAME.R_human[0, s, a_r, a_h, s_next]
        assert done.reward_team == GAME.combine(done.reward_task, done.reward_robot, done.reward_human)


def test_an_uncertain_transition_is_drawn_from_t_reproducibly_per_participant_and_step():
    # Each non-terminal joint action stays where it is with probability 0.3.
    S = GAME.n_states
    stay = np.zeros_like(GAME.T)
    stay[np.arange(S), ..., np.arange(S)] = 1.0
    moving = ~GAME.terminal
    T = GAME.T.copy()
    T[moving] = 0.7 * GAME.T[moving] + 0.3 * stay[moving]
    game = dataclasses.replace(GAME, T=T)
    plan = _plan(game)
    s = game.initial_state
    a_r, a_h = (int(a) for a in np.argwhere(game.available_joint[s] & (game.T[s].max(-1) < 1))[0])
    p = game.T[s, a_r, a_h]
    for participant_seed in (7, 8):
        rows = [Played(seq, 0, 0, 0, s, a_r) for seq in range(400)]
        draws = [outcome(plan, participant_seed, row, a_h).state_after for row in rows]
        # The stored data's reproducibility: the draw of a generator seeded by (participant seed, seq).
        seeded = [
            np.random.default_rng([participant_seed, seq]).choice(game.n_states, p=p) for seq in range(400)
        ]
        assert draws == seeded
        assert set(draws) == set(np.flatnonzero(p))
        assert 0.2 < draws.count(s) / len(draws) < 0.4
