"""The ICPL two-player Markov game (paper, section 3) as dense numpy arrays.

A game is its arrays. Axes, with ``S`` states, ``A_r`` robot actions, ``A_h`` human actions and
``Θ`` hypotheses of the human's individual reward:

- ``T[s, a_r, a_h, s']``: the transition ``T(s' | s, a^r, a^h)``; each row sums to one.
- ``R_task[s, a_r, a_h, s']``: the task reward ``R_θT``, known to both agents.
- ``R_robot[s, a_r, a_h, s']``: the robot's individual reward ``R_θr``, known to both.
- ``R_human[θ, s, a_r, a_h, s']``: the human's individual reward ``R_θh`` under each hypothesis
  ``θ ∈ Θ^h``; only the human knows which ``θ`` is true.

The paper writes the individual rewards ``R_θr(s, a^r, s')`` and ``R_θh(s, a^h, s')``. Both arrays
keep the other agent's action axis too, because when both agents reach for the same last object
the transition alone cannot say who got it (see ``study.domains.decluttering``); a reward that
ignores the other agent's action is simply constant along that axis.
- ``available_robot[s, a_r]`` and ``available_human[s, a_h]``: which actions an agent may choose
  in ``s`` (preconditions; an object type that is gone cannot be chosen).
- ``terminal[s]``: absorbing states with zero reward where a round ends.

The composite reward ``C`` (section 3) is the weighted sum
``w_T R_task + w_r R_robot + w_h R_human``, the plain sum by default as in the paper's
experiments. A round lasts until a terminal state or ``horizon`` steps, whichever comes first.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import overload

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_PROBABILITY_TOLERANCE = 1e-9


def _frozen(array: NDArray[np.generic], dtype: type) -> NDArray[np.generic]:
    out: NDArray[np.generic] = np.array(array, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def _read_only(array: FloatArray) -> FloatArray:
    out = np.asarray(array, dtype=np.float64)
    out.setflags(write=False)
    return out


def expected_over_next_state(T: FloatArray, R: FloatArray) -> FloatArray:
    """``Σ_s' T(s'|s, a_r, a_h) R[..., s, a_r, a_h, s']`` as ``[..., s, a_r, a_h]`` (read-only)."""
    return _read_only(np.einsum("sabt,...sabt->...sab", T, R))


def joint_availability(available_robot: BoolArray, available_human: BoolArray) -> BoolArray:
    """``[s, a_r, a_h]``: both agents may choose their action in ``s``."""
    joint = available_robot[:, :, None] & available_human[:, None, :]
    joint.setflags(write=False)
    return joint


@dataclass(frozen=True, eq=False)
class ICPLGame:
    """An ICPL game ``M = <S, {A^r, A^h}, T, {Θ^r, Θ^h, Θ^T}, R, P_0, γ>`` (section 3).

    The initial state is a single state (the paper's ``P_0`` is a point mass in every domain
    it uses); ``gamma`` is the planners' discount. ``metric_offset`` is added to a round's return
    and to the optimum before taking "% of optimal", for domains whose optimum can be negative
    (Team Space Fortress: +100, as the authors' code does); it is 0 for decluttering.
    ``reward_features[s, a_r, a_h, s', f]`` (optional, named by ``feature_names``) describes what
    happened in a step in the domain's own terms (who completed what, the step itself) for
    learners that fit a reward without knowing its decomposition (MaxEnt IRL).
    Construction validates every shape and probability and raises ``ValueError`` naming what
    was wrong.
    """

    name: str
    T: FloatArray
    R_task: FloatArray
    R_robot: FloatArray
    R_human: FloatArray
    available_robot: BoolArray
    available_human: BoolArray
    terminal: BoolArray
    initial_state: int
    horizon: int
    robot_actions: tuple[str, ...]
    human_actions: tuple[str, ...]
    state_names: tuple[str, ...]
    hypothesis_names: tuple[str, ...]
    gamma: float = 0.99
    composite_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    robot_noop: int | None = None
    human_noop: int | None = None
    metric_offset: float = 0.0
    reward_features: FloatArray | None = None
    feature_names: tuple[str, ...] = ()
    metadata: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, dtype in (
            ("T", np.float64),
            ("R_task", np.float64),
            ("R_robot", np.float64),
            ("R_human", np.float64),
            ("available_robot", np.bool_),
            ("available_human", np.bool_),
            ("terminal", np.bool_),
        ):
            object.__setattr__(self, name, _frozen(getattr(self, name), dtype))
        if self.reward_features is not None:
            object.__setattr__(self, "reward_features", _frozen(self.reward_features, np.float64))
        self._validate()

    # -- validation -------------------------------------------------------------------------

    def _validate(self) -> None:
        if self.T.ndim != 4:
            raise ValueError(f"T must have axes [s, a_r, a_h, s'], got shape {self.T.shape}")
        S, A_r, A_h, S2 = self.T.shape
        if S != S2 or S == 0 or A_r == 0 or A_h == 0:
            raise ValueError(f"T must have shape (S, A_r, A_h, S) with S, A > 0, got {self.T.shape}")
        expected = {
            "R_task": (S, A_r, A_h, S),
            "R_robot": (S, A_r, A_h, S),
            "available_robot": (S, A_r),
            "available_human": (S, A_h),
            "terminal": (S,),
        }
        for name, shape in expected.items():
            actual = getattr(self, name).shape
            if actual != shape:
                raise ValueError(f"{name} must have shape {shape} to match T {self.T.shape}, got {actual}")
        if self.R_human.ndim != 5 or self.R_human.shape[1:] != (S, A_r, A_h, S) or self.R_human.shape[0] == 0:
            raise ValueError(
                f"R_human must have shape (Θ, {S}, {A_r}, {A_h}, {S}) with Θ > 0, got {self.R_human.shape}"
            )
        n_theta = self.R_human.shape[0]
        for name, names, size in (
            ("robot_actions", self.robot_actions, A_r),
            ("human_actions", self.human_actions, A_h),
            ("state_names", self.state_names, S),
            ("hypothesis_names", self.hypothesis_names, n_theta),
        ):
            if len(names) != size:
                raise ValueError(f"{name} has {len(names)} entries, expected {size}")
        for name in ("T", "R_task", "R_robot", "R_human"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} must be finite")
        if np.any(self.T < 0):
            raise ValueError("T has negative probabilities")
        row_sums = self.T.sum(axis=-1)
        worst = float(np.max(np.abs(row_sums - 1.0)))
        if worst > _PROBABILITY_TOLERANCE:
            raise ValueError(
                f"T rows must sum to one over s'; the worst row of {self.T.shape} is off by {worst:.3g}"
            )
        if not np.all(self.available_robot.any(axis=1)) or not np.all(self.available_human.any(axis=1)):
            raise ValueError("every state needs at least one available action for each agent")
        if not 0 <= self.initial_state < S:
            raise ValueError(f"initial_state {self.initial_state} is not a state index in [0, {S})")
        if self.horizon < 1:
            raise ValueError(f"horizon must be at least 1 step, got {self.horizon}")
        if not np.isfinite(self.metric_offset):
            raise ValueError(f"metric_offset must be finite, got {self.metric_offset}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must lie in [0, 1], got {self.gamma}")
        for side, noop, size in (
            ("robot_noop", self.robot_noop, A_r),
            ("human_noop", self.human_noop, A_h),
        ):
            if noop is not None and not 0 <= noop < size:
                raise ValueError(f"{side} {noop} is not an action index in [0, {size})")
        if self.reward_features is not None:
            features = self.reward_features
            if features.ndim != 5 or features.shape[:4] != self.T.shape:
                raise ValueError(
                    f"reward_features must have shape {(*self.T.shape, 'F')}, got {features.shape}"
                )
            if len(self.feature_names) != features.shape[4]:
                raise ValueError(
                    f"feature_names has {len(self.feature_names)} entries for {features.shape[4]} features"
                )
            if not np.all(np.isfinite(features)):
                raise ValueError("reward_features must be finite")
        ends = np.flatnonzero(self.terminal)
        if ends.size:
            if not np.allclose(self.T[ends, :, :, ends], 1.0):
                raise ValueError("terminal states must be absorbing")
            for name in ("R_task", "R_robot"):
                if np.any(getattr(self, name)[ends] != 0):
                    raise ValueError(f"{name} must be zero from terminal states")
            if np.any(self.R_human[:, ends] != 0):
                raise ValueError("R_human must be zero from terminal states")

    # -- sizes --------------------------------------------------------------------------------

    @property
    def n_states(self) -> int:
        """Number of states ``|S|``."""
        return int(self.T.shape[0])

    @property
    def n_robot_actions(self) -> int:
        """Number of robot actions ``|A^r|``."""
        return int(self.T.shape[1])

    @property
    def n_human_actions(self) -> int:
        """Number of human actions ``|A^h|``."""
        return int(self.T.shape[2])

    @property
    def n_hypotheses(self) -> int:
        """Size of the hypothesis space ``|Θ^h|``."""
        return int(self.R_human.shape[0])

    # -- derived arrays ------------------------------------------------------------------------

    @cached_property
    def available_joint(self) -> BoolArray:
        """``available_joint[s, a_r, a_h]``: both actions may be chosen in ``s``."""
        return joint_availability(self.available_robot, self.available_human)

    @overload
    def combine(self, task: float, robot: float, human: float) -> float: ...
    @overload
    def combine(self, task: FloatArray, robot: FloatArray, human: FloatArray) -> FloatArray: ...
    def combine(
        self, task: float | FloatArray, robot: float | FloatArray, human: float | FloatArray
    ) -> object:
        """The composite reward ``w_T task + w_r robot + w_h human`` of its components (section 3)."""
        w_task, w_robot, w_human = self.composite_weights
        return w_task * task + w_robot * robot + w_human * human

    def composite_reward(self, theta: int) -> FloatArray:
        """``C[s, a_r, a_h, s']`` under hypothesis ``theta`` (section 3)."""
        self._check_theta(theta)
        return np.asarray(self.combine(self.R_task, self.R_robot, self.R_human[theta]))

    @cached_property
    def expected_known_reward(self) -> FloatArray:
        """``Σ_s' T(s'|s,a_r,a_h) (w_T R_task + w_r R_robot)`` as ``[s, a_r, a_h]``."""
        return expected_over_next_state(self.T, self.combine(self.R_task, self.R_robot, np.zeros(())))

    @cached_property
    def expected_human_reward(self) -> FloatArray:
        """``Σ_s' T(s'|s,a_r,a_h) w_h R_human[θ]`` as ``[θ, s, a_r, a_h]``."""
        zero = np.zeros(())
        return expected_over_next_state(self.T, self.combine(zero, zero, self.R_human))

    @cached_property
    def expected_composite_reward(self) -> FloatArray:
        """``E_T[C]`` for every hypothesis, as ``[θ, s, a_r, a_h]``."""
        return _read_only(self.expected_known_reward[None] + self.expected_human_reward)

    def _check_theta(self, theta: int) -> None:
        if not 0 <= theta < self.n_hypotheses:
            raise ValueError(f"hypothesis index {theta} is not in [0, {self.n_hypotheses})")

    def check_state(self, s: int) -> None:
        """Raise ``ValueError`` unless ``s`` is a state index."""
        if not 0 <= s < self.n_states:
            raise ValueError(f"state {s} is not a state index in [0, {self.n_states})")
