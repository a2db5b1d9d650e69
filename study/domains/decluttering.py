"""The collaborative decluttering task (paper, section 5) and the dishwasher example (Figure 6).

K object types, each with a weight and a fragility, lie on a table, ``counts[k]`` of type ``k``.
Each agent's actions are "clean up type k" (one per type) and No-Op (the last action). A state
is the vector of remaining counts, indexed in mixed radix (type 0 varies slowest).

Dynamics, used identically by the environment, every planner and every simulated human because
they all read the same arrays:

- A *heavy* object is removed only when both agents choose its type in the same step; both
  agents then receive their individual reward for it. Chosen alone, it does not move.
- A *light* object chosen by one agent is removed by that agent.
- **The contested-object rule** (``Preset.contested``). When both agents choose the same light
  type, each removes one object while objects remain; if only one is left, the agent the preset
  names gets it and the other's action has no effect. The ``paper`` preset gives it to the
  *robot*, as the paper's Figure 6 narrates ("if the robot reaches for the cup, it leaves the
  human with no choice but to unload one of the three remaining bowls"); the ``authors-code``
  preset gives it to the *human*, as the authors' code does. Either way it is one rule per game,
  held in its arrays, so the environment, every planner and every simulated human apply it alike.
- Choosing a type with no object left is not available (``available_*`` is false), No-Op always is.

Rewards: the task reward pays ``per_object`` for every object removed in the step plus
``step_cost`` on every step taken from a non-terminal state; individual rewards pay the agent's
value for the type it removed. The reward features (for MaxEnt IRL) are, per type, "the robot removed
one" and "the human removed one", plus "a step was taken"; the composite reward is linear in them.
The round ends when the table is empty (terminal) or after
``horizon`` steps.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from study.game import FloatArray, ICPLGame


@dataclass(frozen=True)
class ObjectType:
    """One kind of object: its label, whether it needs both arms, and its fragility."""

    name: str
    heavy: bool
    fragile: bool


PAPER_TYPES: tuple[ObjectType, ...] = (
    ObjectType("heavy fragile", heavy=True, fragile=True),
    ObjectType("heavy non-fragile", heavy=True, fragile=False),
    ObjectType("light fragile", heavy=False, fragile=True),
)
"""The three object types of section 5."""


@dataclass(frozen=True)
class Preset:
    """The reward and learner settings that the paper and the authors' code disagree on.

    See ``../shared/notes/paper-and-authors-code.md``. ``integer_values`` draws the human's values
    from the integers ``value_low .. value_high - 1``; otherwise uniformly from
    ``[value_low, value_high)``.
    """

    name: str
    per_object: float
    step_cost: float
    value_low: float
    value_high: float
    integer_values: bool
    robot_beta: float
    info_gain_weight: float
    learning_starts_round: int
    humans_may_noop: bool
    contested: str
    horizon: int = 21
    gamma: float = 0.99


PRESETS: dict[str, Preset] = {
    "paper": Preset(
        name="paper",
        per_object=2.0,
        step_cost=-1.0,
        value_low=1.0,
        value_high=10.0,
        integer_values=False,
        robot_beta=1.0,
        info_gain_weight=10.0,
        learning_starts_round=0,
        humans_may_noop=True,
        contested="robot",
    ),
    "authors-code": Preset(
        name="authors-code",
        per_object=0.0,
        step_cost=-2.0,
        value_low=3,
        value_high=10,
        integer_values=True,
        robot_beta=5.0,
        info_gain_weight=10.0,
        learning_starts_round=1,
        humans_may_noop=False,
        contested="human",
    ),
}


def get_preset(name: str) -> Preset:
    """Look up a preset by name, raising ``ValueError`` for an unknown one."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}") from None


@dataclass(frozen=True)
class DeclutterConfig:
    """One configuration: the values per object type and the hypothesis space ``Θ^h``.

    ``hypotheses[i]`` is a candidate vector of human values per type; ``true_hypothesis`` indexes
    the human's actual values in it.
    """

    human_values: tuple[float, ...]
    robot_values: tuple[float, ...]
    counts: tuple[int, ...]
    hypotheses: tuple[tuple[float, ...], ...]

    @property
    def true_hypothesis(self) -> int:
        """Index of the human's true values in ``hypotheses``."""
        return self.hypotheses.index(self.human_values)


def distinct_permutations(values: tuple[float, ...]) -> tuple[tuple[float, ...], ...]:
    """The distinct permutations of ``values`` in lexicographic order of positions (section 5)."""
    seen: dict[tuple[float, ...], None] = {}
    for perm in itertools.permutations(values):
        seen.setdefault(tuple(float(v) for v in perm), None)
    return tuple(seen)


def sample_configuration(
    rng: np.random.Generator, preset: Preset, counts: tuple[int, ...] = (1, 1, 1)
) -> DeclutterConfig:
    """Draw a random configuration as in section 5.

    The human's value for each type comes from the preset's distribution; the robot's values are
    a random permutation of the human's; ``Θ^h`` is the set of distinct permutations of the
    human's values (so it holds the truth).
    """
    n_types = len(counts)
    if n_types == 0:
        raise ValueError("counts must name at least one object type")
    if preset.integer_values:
        human = rng.integers(int(preset.value_low), int(preset.value_high), size=n_types).astype(float)
    else:
        human = rng.uniform(preset.value_low, preset.value_high, size=n_types)
    human_values = tuple(float(v) for v in human)
    robot_values = tuple(float(v) for v in rng.permutation(human))
    return DeclutterConfig(
        human_values=human_values,
        robot_values=robot_values,
        counts=tuple(int(c) for c in counts),
        hypotheses=distinct_permutations(human_values),
    )


def _decode(index: int, radix: tuple[int, ...]) -> tuple[int, ...]:
    digits = []
    for base in reversed(radix):
        digits.append(index % base)
        index //= base
    return tuple(reversed(digits))


CONTESTED_RULES = ("human", "robot")
"""Who gets the last light object of a type when both agents choose it."""


def step_outcome(
    counts: tuple[int, ...], a_r: int, a_h: int, types: tuple[ObjectType, ...], contested: str
) -> tuple[tuple[int, ...], int | None, int | None]:
    """Apply one joint action to ``counts``: the next counts and the type each agent removed.

    Action ``k < K`` means "clean up type k", ``K`` is No-Op; ``contested`` names who gets the
    last light object both chose. Returns ``(next_counts, robot_removed, human_removed)`` with
    ``None`` for "removed nothing".
    """
    if contested not in CONTESTED_RULES:
        raise ValueError(f"contested must be one of {CONTESTED_RULES}, got {contested!r}")
    n_types = len(types)
    left = list(counts)
    removed: dict[str, int | None] = {"robot": None, "human": None}
    if a_h < n_types and a_r == a_h and types[a_h].heavy:
        if left[a_h] > 0:
            left[a_h] -= 1
            removed["robot"] = removed["human"] = a_h
        return tuple(left), removed["robot"], removed["human"]
    first, second = ("human", "robot") if contested == "human" else ("robot", "human")
    for agent in (first, second):
        a = a_h if agent == "human" else a_r
        if a < n_types and not types[a].heavy and left[a] > 0:
            left[a] -= 1
            removed[agent] = a
    return tuple(left), removed["robot"], removed["human"]


def declutter_game(
    config: DeclutterConfig,
    *,
    preset: Preset,
    types: tuple[ObjectType, ...] = PAPER_TYPES,
    name: str = "decluttering",
) -> ICPLGame:
    """Build the decluttering ICPL game for ``config`` under ``preset``'s task reward."""
    n_types = len(types)
    for field_name in ("human_values", "robot_values", "counts"):
        if len(getattr(config, field_name)) != n_types:
            raise ValueError(
                f"{field_name} has {len(getattr(config, field_name))} entries for {n_types} object types"
            )
    if preset.contested not in CONTESTED_RULES:
        raise ValueError(f"contested must be one of {CONTESTED_RULES}, got {preset.contested!r}")
    if any(c < 0 for c in config.counts):
        raise ValueError(f"object counts must be non-negative, got {config.counts}")
    if not config.hypotheses or any(len(h) != n_types for h in config.hypotheses):
        raise ValueError(f"every hypothesis needs one value per object type ({n_types})")
    if config.human_values not in config.hypotheses:
        raise ValueError("the human's true values must be one of the hypotheses")

    radix = tuple(c + 1 for c in config.counts)
    n_states = int(np.prod(radix))
    n_actions = n_types + 1
    states = [_decode(i, radix) for i in range(n_states)]
    index = {counts: i for i, counts in enumerate(states)}

    T = np.zeros((n_states, n_actions, n_actions, n_states))
    R_task = np.zeros_like(T)
    R_robot = np.zeros_like(T)
    human_gain = np.zeros((n_types, n_states, n_actions, n_actions, n_states))
    features = np.zeros((n_states, n_actions, n_actions, n_states, 2 * n_types + 1))
    terminal = np.array([sum(c) == 0 for c in states])
    available = np.ones((n_states, n_actions), dtype=bool)
    for s, counts in enumerate(states):
        available[s, :n_types] = np.array(counts) > 0
        for a_r, a_h in itertools.product(range(n_actions), repeat=2):
            left, robot_removed, human_removed = step_outcome(counts, a_r, a_h, types, preset.contested)
            s2 = index[left]
            T[s, a_r, a_h, s2] = 1.0
            if terminal[s]:
                continue
            R_task[s, a_r, a_h, s2] = preset.per_object * (sum(counts) - sum(left)) + preset.step_cost
            features[s, a_r, a_h, s2, -1] = 1.0
            if robot_removed is not None:
                R_robot[s, a_r, a_h, s2] = config.robot_values[robot_removed]
                features[s, a_r, a_h, s2, robot_removed] = 1.0
            if human_removed is not None:
                human_gain[human_removed, s, a_r, a_h, s2] = 1.0
                features[s, a_r, a_h, s2, n_types + human_removed] = 1.0
    hypotheses: FloatArray = np.array(config.hypotheses, dtype=float)
    R_human = np.einsum("qk,ksabt->qsabt", hypotheses, human_gain)

    actions = (*(f"clean up {t.name}" for t in types), "no-op")
    return ICPLGame(
        name=name,
        T=T,
        R_task=R_task,
        R_robot=R_robot,
        R_human=R_human,
        available_robot=available,
        available_human=available.copy(),
        terminal=terminal,
        initial_state=index[config.counts],
        horizon=preset.horizon,
        robot_actions=actions,
        human_actions=actions,
        state_names=tuple(",".join(map(str, c)) for c in states),
        hypothesis_names=tuple(",".join(f"{v:g}" for v in h) for h in config.hypotheses),
        gamma=preset.gamma,
        robot_noop=n_types,
        human_noop=n_types,
        reward_features=features,
        feature_names=(
            *(f"robot removed {t.name}" for t in types),
            *(f"human removed {t.name}" for t in types),
            "step",
        ),
        metadata={"types": types, "counts": config.counts, "states": tuple(states)},
    )


DISHWASHER_TYPES: tuple[ObjectType, ...] = (
    ObjectType("cup", heavy=False, fragile=True),
    ObjectType("bowl", heavy=False, fragile=True),
)

DISHWASHER_PRESET = Preset(
    name="figure6",
    per_object=1.0,
    step_cost=0.0,
    value_low=0.0,
    value_high=0.0,
    integer_values=True,
    robot_beta=1.0,
    info_gain_weight=10.0,
    learning_starts_round=0,
    humans_may_noop=True,
    contested="robot",
)
"""Figure 6: +1 per object loaded and no step cost."""

DISHWASHER_CONFIG = DeclutterConfig(
    human_values=(10.0, 4.0),
    robot_values=(7.0, 4.0),
    counts=(1, 3),
    hypotheses=((10.0, 4.0), (4.0, 10.0)),
)
"""Figure 6: one cup and three bowls; robot cup 7, bowl 4; human cup 10, bowl 4."""


def dishwasher_game() -> ICPLGame:
    """The dishwasher example of Figure 6 (appendix 9.2.1)."""
    return declutter_game(
        DISHWASHER_CONFIG, preset=DISHWASHER_PRESET, types=DISHWASHER_TYPES, name="dishwasher"
    )
