"""Team Space Fortress (paper, section 10; Figure 11).

The team defeats an enemy ship: one agent acts as bait while the other shoots. Each agent's
actions are, in the paper's order, *act as bait*, *position to bait*, *wait*, *position to
shoot* and *shoot*; *wait* is the No-Op. The four other actions are *task actions*: completing
one is what the history records.

**State.** Who (nobody, the robot or the human) has completed each task action. That is all the
preconditions need, so a state is the tuple ``(owner of act as bait, owner of position to bait,
owner of position to shoot, owner of shoot)``. Only the histories reachable from "nothing done"
are states.

**Preconditions** (``available_robot`` / ``available_human``), judged on the state before the step:

- every task action can be completed once in total, by either agent;
- an agent completes at most ``MAX_COMPLETED_PER_AGENT`` (3) task actions in a round;
- *act as bait* needs the agent's *own* completed *position to bait*;
- *shoot* needs the agent's own completed *position to shoot* and a completed *act as bait* by anyone;
- *wait* is always available.

The paper's "an agent cannot act as bait if the other agent has already positioned themselves to
bait, and similarly for the shooter" and "an agent cannot position to bait once the other has"
both follow from the first and third rules. With the cap of 3 no agent can play both roles, and an
agent that positions for both roles deadlocks the round: it can never finish.

**Both agents choose the same task action in one step** (possible only for the two *position*
actions, since the others need the agent's own position): the *robot* completes it and the
human's action has no effect. This is the order in which the authors' code resolves a joint
step, and it is what Figure 11 narrates ("the BaL robot goes straight for acting as bait, which
prohibits the human from doing so as well"). It is one rule, held in the arrays, so the
environment, every planner and every simulated human apply it alike. Otherwise the two actions
of a step are simultaneous: a bait completed in a step does not enable a shot in the same step.
An unavailable action, should anyone pass one, completes nothing.

**Rewards.** The task reward is ``step_cost`` (-2) on every step from a non-terminal state and 0
on the step that completes *shoot*, which ends the round (terminal). Each agent receives its
individual value for the task action it completed in the step; *wait* earns nothing. The reward
features (for MaxEnt IRL) are, per agent and task action, "completed it", plus "a step was taken"
and "shoot was completed"; the composite reward is ``values · completed + step_cost · (step -
shoot completed)``, linear in them.

**Values and hypotheses** (``sample_configuration``). A *bait-leaning* value vector values the
two bait actions at ``rng.integers(6, 10)`` each and the two shooter actions at
``rng.integers(-3, 3)`` each; its *mirror* swaps the roles (position to bait <-> position to
shoot, act as bait <-> shoot), which is the reversal of the vector in the paper's action order.
``Θ^h`` is {bait-lover, shooter-lover} = {v, mirror(v)} for one drawn bait-leaning ``v``; the
robot's proficiency is its own independently drawn vector, bait- or shoot-leaning by a fair coin.

Differences from the authors' code (see ``../shared/notes/paper-and-authors-code.md``): there
*wait* is a once-only task action with its own value in -3..2 that counts towards the cap, the
two hypotheses are drawn independently rather than as mirrors, a step costs -2 or -10 depending
on the file version, and no action is masked (an illegal one fails). We follow the notes' reading:
*wait* is the paper's No-Op. ``metric_offset`` is +100 as in their code, since optima can be
negative; with a horizon of 21 steps no return on sampled values is below ``21 · (-2) + 6 · (-3) = -60``.
The horizon of 21 steps is the authors' cut (the same as decluttering); the task needs 3.

**Figure 11 is not reproduced** by this reading (``FIGURE_11_CONFIG``; optimum 18). BaL's first
action is *position to bait* (Eq. 4 scores: bait 13.88, wait 9.55, position to shoot 4.69), as the
paper says. BaISL with its defaults (``w = 10``, ``λ = 0.9``, ``β = 1``) takes the bait role too:
α = 1 and waiting does carry more information (``I`` = 0.107 against 0.066 for position to bait),
but a wait the human does not answer by baiting costs a step, and ``10 · 0.041 = 0.41`` cannot
offset the 4.33-point gap (Eq. 8 scores: bait 14.54, wait 10.62). Only ``w`` above about 106 makes
BaISL wait, after which the story of Figure 11 plays out and the round reaches the optimum. None
of the robot values tried (bait/shoot 6/2, 3/2, 1/0, 2/2, 0/0) helps: even a robot without any
preference loses 1.2 points in expectation by waiting, against the same 0.041 of information.

Note on the myopic simulated humans of ``study.humans``: they compare one step's reward, and the
step that completes *shoot* pays ``0 + v`` against ``step_cost`` for waiting, so a shooter whose
value for *shoot* is below ``step_cost`` (here -3 < -2) never shoots and the round runs to the
horizon. The Figure 11 round with BaISL's defaults ends that way (return -33).
"""

from __future__ import annotations

import itertools
from collections import deque
from dataclasses import dataclass

import numpy as np

from study.game import ICPLGame

ACTIONS: tuple[str, ...] = ("act as bait", "position to bait", "wait", "position to shoot", "shoot")
"""Each agent's actions in the paper's order (section 10)."""

ACT_AS_BAIT, POSITION_TO_BAIT, WAIT, POSITION_TO_SHOOT, SHOOT = range(5)

TASK_ACTIONS: tuple[int, ...] = (ACT_AS_BAIT, POSITION_TO_BAIT, POSITION_TO_SHOOT, SHOOT)
"""The actions a history records; value vectors and state tuples follow this order."""

NOBODY, ROBOT, HUMAN = 0, 1, 2
"""Who completed a task action, as stored in a state."""

MAX_COMPLETED_PER_AGENT = 3
"""At most this many task actions per agent and round (as the notes' reading of the authors' code)."""

BAIT_VALUES = (6, 10)
"""``rng.integers`` bounds for a favoured role's two actions (the upper bound is exclusive)."""

OTHER_VALUES = (-3, 3)
"""``rng.integers`` bounds for the other role's two actions."""

History = tuple[int, int, int, int]
"""The owner (``NOBODY``, ``ROBOT`` or ``HUMAN``) of each task action, in ``TASK_ACTIONS`` order."""

START: History = (NOBODY, NOBODY, NOBODY, NOBODY)

_SLOT = {action: i for i, action in enumerate(TASK_ACTIONS)}
_OWNER_LABEL = {NOBODY: "-", ROBOT: "R", HUMAN: "H"}
_ABBREVIATION = {ACT_AS_BAIT: "AB", POSITION_TO_BAIT: "PB", POSITION_TO_SHOOT: "PS", SHOOT: "SH"}


@dataclass(frozen=True)
class SpaceFortressConfig:
    """One configuration: individual values per task action and the hypothesis space ``Θ^h``.

    Value vectors follow ``TASK_ACTIONS`` (act as bait, position to bait, position to shoot,
    shoot). ``hypotheses[i]`` is a candidate vector of human values; ``true_hypothesis`` indexes
    the human's actual values in it.
    """

    human_values: tuple[float, ...]
    robot_values: tuple[float, ...]
    hypotheses: tuple[tuple[float, ...], ...]

    @property
    def true_hypothesis(self) -> int:
        """Index of the human's true values in ``hypotheses``."""
        return self.hypotheses.index(self.human_values)


def mirror(values: tuple[float, ...]) -> tuple[float, ...]:
    """Swap the bait and shooter roles of a value vector: the shooter-lover of a bait-lover."""
    if len(values) != len(TASK_ACTIONS):
        raise ValueError(f"a value vector has one entry per task action ({len(TASK_ACTIONS)}), got {values}")
    return tuple(reversed(values))


def _bait_leaning(rng: np.random.Generator) -> tuple[float, ...]:
    favoured = rng.integers(*BAIT_VALUES, size=2)
    other = rng.integers(*OTHER_VALUES, size=2)
    position_to_bait, act_as_bait = (float(v) for v in favoured)
    position_to_shoot, shoot = (float(v) for v in other)
    return (act_as_bait, position_to_bait, position_to_shoot, shoot)


def sample_configuration(rng: np.random.Generator) -> SpaceFortressConfig:
    """Draw a random configuration (section 10: "we randomly sample the reward values").

    The draws, in order: the human's role (``rng.integers(2)``: 0 bait-lover, 1 shooter-lover);
    a bait-leaning vector ``v`` (``rng.integers(6, 10, size=2)`` for position to bait and act as
    bait, then ``rng.integers(-3, 3, size=2)`` for position to shoot and shoot); then the same
    three draws for the robot's proficiency. ``Θ^h = (v, mirror(v))`` and the human's values are
    the hypothesis its role names; the robot's values are its own ``v_r`` or ``mirror(v_r)``.
    """
    human_role = int(rng.integers(2))
    bait_lover = _bait_leaning(rng)
    robot_role = int(rng.integers(2))
    robot_bait = _bait_leaning(rng)
    hypotheses = (bait_lover, mirror(bait_lover))
    return SpaceFortressConfig(
        human_values=hypotheses[human_role],
        robot_values=(robot_bait, mirror(robot_bait))[robot_role],
        hypotheses=hypotheses,
    )


def available_actions(history: History, agent: int) -> tuple[bool, ...]:
    """Which of ``ACTIONS`` ``agent`` (``ROBOT`` or ``HUMAN``) may choose after ``history``."""
    if agent not in (ROBOT, HUMAN):
        raise ValueError(f"agent must be ROBOT ({ROBOT}) or HUMAN ({HUMAN}), got {agent}")
    _check_history(history)
    owner = dict(zip(TASK_ACTIONS, history, strict=True))
    under_cap = sum(o == agent for o in history) < MAX_COMPLETED_PER_AGENT
    legal = {
        ACT_AS_BAIT: owner[POSITION_TO_BAIT] == agent,
        POSITION_TO_BAIT: True,
        POSITION_TO_SHOOT: True,
        SHOOT: owner[POSITION_TO_SHOOT] == agent and owner[ACT_AS_BAIT] != NOBODY,
    }
    return tuple(a == WAIT or (under_cap and owner[a] == NOBODY and legal[a]) for a in range(len(ACTIONS)))


def step_outcome(history: History, a_r: int, a_h: int) -> tuple[History, int | None, int | None]:
    """Apply the joint action ``(a_r, a_h)`` to ``history``.

    Returns ``(next_history, robot_completed, human_completed)``, the latter two the task action
    each agent completed or ``None``. When both choose the same task action the robot completes it.
    """
    for name, action in (("a_r", a_r), ("a_h", a_h)):
        if not 0 <= action < len(ACTIONS):
            raise ValueError(f"{name} {action} is not an action index in [0, {len(ACTIONS)})")
    robot_completed = a_r if a_r != WAIT and available_actions(history, ROBOT)[a_r] else None
    human_completed = a_h if a_h != WAIT and available_actions(history, HUMAN)[a_h] else None
    if human_completed == robot_completed:
        human_completed = None
    after = list(history)
    for agent, completed in ((ROBOT, robot_completed), (HUMAN, human_completed)):
        if completed is not None:
            after[_SLOT[completed]] = agent
    return (after[0], after[1], after[2], after[3]), robot_completed, human_completed


def is_terminal(history: History) -> bool:
    """The round ends once *shoot* has been completed."""
    return history[_SLOT[SHOOT]] != NOBODY


def reachable_histories() -> tuple[History, ...]:
    """Every history reachable from ``START`` by available joint actions, in breadth-first order."""
    seen = {START: None}
    frontier = deque([START])
    while frontier:
        history = frontier.popleft()
        robot, human = available_actions(history, ROBOT), available_actions(history, HUMAN)
        for a_r, a_h in itertools.product(range(len(ACTIONS)), repeat=2):
            if robot[a_r] and human[a_h]:
                after, _, _ = step_outcome(history, a_r, a_h)
                if after not in seen:
                    seen[after] = None
                    frontier.append(after)
    return tuple(seen)


def _check_history(history: History) -> None:
    if len(history) != len(TASK_ACTIONS) or any(o not in (NOBODY, ROBOT, HUMAN) for o in history):
        raise ValueError(f"a history names an owner in {{0, 1, 2}} per task action, got {history}")


def _check_config(config: SpaceFortressConfig) -> None:
    n = len(TASK_ACTIONS)
    for field_name in ("human_values", "robot_values"):
        values = getattr(config, field_name)
        if len(values) != n:
            raise ValueError(f"{field_name} has {len(values)} entries for {n} task actions")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{field_name} must be finite, got {values}")
    if not config.hypotheses or any(len(h) != n for h in config.hypotheses):
        raise ValueError(f"every hypothesis needs one value per task action ({n})")
    if config.human_values not in config.hypotheses:
        raise ValueError("the human's true values must be one of the hypotheses")


def _state_name(history: History) -> str:
    return " ".join(
        f"{_ABBREVIATION[a]}:{_OWNER_LABEL[o]}" for a, o in zip(TASK_ACTIONS, history, strict=True)
    )


def space_fortress_game(
    config: SpaceFortressConfig,
    *,
    step_cost: float = -2.0,
    horizon: int = 21,
    gamma: float = 0.99,
    name: str = "team space fortress",
) -> ICPLGame:
    """Build the Team Space Fortress ICPL game for ``config`` (section 10).

    Args:
        config: the agents' individual values and the hypothesis space.
        step_cost: the task reward of a step that does not complete *shoot* (notes: -2).
        horizon: steps after which a round is cut (the authors' 21; the task needs 3).
        gamma: the planners' discount.
        name: how the game is labelled.
    """
    _check_config(config)
    if not np.isfinite(step_cost):
        raise ValueError(f"step_cost must be finite, got {step_cost}")
    histories = reachable_histories()
    index = {h: i for i, h in enumerate(histories)}
    n_states, n_actions, n_task = len(histories), len(ACTIONS), len(TASK_ACTIONS)

    T = np.zeros((n_states, n_actions, n_actions, n_states))
    R_task = np.zeros_like(T)
    robot_completed = np.zeros((n_task, *T.shape))
    human_completed = np.zeros((n_task, *T.shape))
    features = np.zeros((*T.shape, 2 * n_task + 2))
    terminal = np.array([is_terminal(h) for h in histories])
    available_robot = np.array([available_actions(h, ROBOT) for h in histories])
    available_human = np.array([available_actions(h, HUMAN) for h in histories])
    for s, history in enumerate(histories):
        for a_r, a_h in itertools.product(range(n_actions), repeat=2):
            after, by_robot, by_human = step_outcome(history, a_r, a_h)
            s2 = index[after]
            T[s, a_r, a_h, s2] = 1.0
            if terminal[s]:
                continue
            finished = terminal[s2]
            R_task[s, a_r, a_h, s2] = 0.0 if finished else step_cost
            features[s, a_r, a_h, s2, -2] = 1.0
            features[s, a_r, a_h, s2, -1] = float(finished)
            if by_robot is not None:
                robot_completed[_SLOT[by_robot], s, a_r, a_h, s2] = 1.0
                features[s, a_r, a_h, s2, _SLOT[by_robot]] = 1.0
            if by_human is not None:
                human_completed[_SLOT[by_human], s, a_r, a_h, s2] = 1.0
                features[s, a_r, a_h, s2, n_task + _SLOT[by_human]] = 1.0
    R_robot = np.tensordot(np.array(config.robot_values, dtype=float), robot_completed, axes=1)
    R_human = np.tensordot(np.array(config.hypotheses, dtype=float), human_completed, axes=1)

    return ICPLGame(
        name=name,
        T=T,
        R_task=R_task,
        R_robot=R_robot,
        R_human=R_human,
        available_robot=available_robot,
        available_human=available_human,
        terminal=terminal,
        initial_state=index[START],
        horizon=horizon,
        robot_actions=ACTIONS,
        human_actions=ACTIONS,
        state_names=tuple(_state_name(h) for h in histories),
        hypothesis_names=tuple(",".join(f"{v:g}" for v in h) for h in config.hypotheses),
        gamma=gamma,
        robot_noop=WAIT,
        human_noop=WAIT,
        metric_offset=100.0,
        reward_features=features,
        feature_names=(
            *(f"robot completed {ACTIONS[a]}" for a in TASK_ACTIONS),
            *(f"human completed {ACTIONS[a]}" for a in TASK_ACTIONS),
            "step",
            "shoot completed",
        ),
        metadata={"histories": histories},
    )


FIGURE_11_CONFIG = SpaceFortressConfig(
    human_values=(9.0, 9.0, -3.0, -3.0),
    robot_values=(6.0, 6.0, 2.0, 2.0),
    hypotheses=((9.0, 9.0, -3.0, -3.0), (-3.0, -3.0, 9.0, 9.0)),
)
"""Figure 11: a human who strongly prefers bait, a robot that slightly prefers it.

"Strongly" and "slightly" are read within the sampler's ranges: the human's bait values are the
largest the sampler draws (9) and its shooter values the smallest (-3), a 12-point preference;
the robot is bait-leaning with the smallest preference a bait-leaning draw allows, bait 6 over
shoot 2. ``Θ^h`` is the bait-lover and its mirror, as ``sample_configuration`` builds it.
"""


def figure_11_game() -> ICPLGame:
    """The Figure 11 scenario; the human's true hypothesis is index 0 (the bait-lover)."""
    return space_fortress_game(FIGURE_11_CONFIG, name="team space fortress (figure 11)")
