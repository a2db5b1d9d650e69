"""The paper's simulated experiments as data, and the pure core that runs them.

An experiment (``EXPERIMENTS``) names a domain, the robots, the simulated human models with their
``β``, the robots' ``β``, the ``λ`` values, how many random configurations and how many rounds;
``Settings`` is one fully resolved run (the reward preset and the robot settings filled in, see
``settings_for``). The work splits by configuration: ``configurations`` draws them (configuration
``i`` from its own seed, derived from ``(seed, i)``, so it depends neither on how many are drawn
nor on which process plays it) and ``run_configuration`` plays every robot x human x ``β`` x robot
``β`` x ``λ`` game of one configuration with ``study.interaction.interact``. ``summarize`` turns
the games into the mean and standard error of the metric per robot, human, ``β``, robot ``β``,
``λ`` and round, with the share of stalled rounds; ``paired`` gives the configuration-by-
configuration differences between two robots.

Random streams, all derived with ``numpy.random.SeedSequence`` from the run's seed: the
configuration's draw from ``(seed, i)``; the game's stream (the human's choices and the
transitions) from ``(seed, i, human, β)``, so every robot, every robot ``β`` and every ``λ`` meets
the same stream (common random numbers); the robot's tie-breaking seed from ``(seed, i, robot)``.

Two metrics (``METRICS``): ``optimum``, the paper's ``study.interaction.fraction_of_optimal``,
``max(0, R + c) / (R* + c)`` with ``R*`` the full-information optimum of the configuration and
``c`` the game's ``metric_offset``, so a negative return counts as 0; and ``baseline``,
``study.interaction.fraction_of_baseline_gap``, ``(R - B) / (R* - B)`` with ``B`` the return of
the robot that always waits with the same human in the same round. ``check_settings`` refuses,
before any game, a configuration the chosen metric cannot score.
"""

from __future__ import annotations

import inspect
import itertools
import math
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from study.birl import check_beta, check_lambda
from study.domains.decluttering import (
    DISHWASHER_CONFIG,
    DISHWASHER_PRESET,
    DISHWASHER_TYPES,
    PAPER_TYPES,
    PRESETS,
    DeclutterConfig,
    Preset,
    declutter_game,
    dishwasher_game,
    distinct_permutations,
    sample_configuration,
)
from study.game import ICPLGame
from study.interaction import InteractionResult, fraction_of_baseline_gap, fraction_of_optimal, interact
from study.pedagogy import DEFAULT_LOOKAHEAD, PragPedSolution, check_pedagogic_model
from study.planning import optimal_return
from study.robots.maxent import MaxEntFitStore
from study.robots.registry import HUMANS, ROBOTS, make_human, make_robot

INF = float("inf")
PAPER_LAMBDA = 0.9
"""``λ`` of Algorithm 1 in every experiment but Figure 7 (section 9.3.3)."""


# -- domains ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Domain:
    """How an experiment draws, builds and describes the configurations of one task.

    Attributes:
        name: the domain's name on the command line.
        presets: the presets it accepts; each carries the default robot settings and, for
            decluttering, the rewards (Team Space Fortress has its own rewards, so there a
            preset only chooses the robot settings).
        default_preset: the preset used when none is named.
        type_names: the object (or action) types whose values describe a configuration.
        default_counts: objects per type at the start of a round; empty where the domain
            has no counts (Team Space Fortress).
        sample: ``(rng, preset, counts) -> configuration``.
        build: ``(configuration, preset) -> ICPLGame``.
        values: ``configuration -> (human values, robot values)`` per type.
        true_hypothesis: ``configuration -> index of the human's true θ^h``.
        single_configuration: the domain is one fixed example (Figure 6).
        accepts_config_file: configurations can be given by ``configuration_from_mapping``.
    """

    name: str
    presets: Mapping[str, Preset]
    default_preset: str
    type_names: tuple[str, ...]
    default_counts: tuple[int, ...]
    sample: Callable[[np.random.Generator, Preset, tuple[int, ...]], Any]
    build: Callable[[Any, Preset], ICPLGame]
    values: Callable[[Any], tuple[tuple[float, ...], tuple[float, ...]]]
    true_hypothesis: Callable[[Any], int]
    single_configuration: bool = False
    accepts_config_file: bool = False


def _values(config: Any) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A configuration's human and robot values (decluttering and Team Space Fortress alike)."""
    return tuple(config.human_values), tuple(config.robot_values)


def _true_hypothesis(config: Any) -> int:
    return int(config.true_hypothesis)


def _declutter() -> Domain:
    return Domain(
        name="declutter",
        presets=PRESETS,
        default_preset="paper",
        type_names=tuple(t.name for t in PAPER_TYPES),
        default_counts=(1, 1, 1),
        sample=sample_configuration,
        build=lambda config, preset: declutter_game(config, preset=preset),
        values=_values,
        true_hypothesis=_true_hypothesis,
        accepts_config_file=True,
    )


def _dishwasher() -> Domain:
    return Domain(
        name="dishwasher",
        presets={DISHWASHER_PRESET.name: DISHWASHER_PRESET},
        default_preset=DISHWASHER_PRESET.name,
        type_names=tuple(t.name for t in DISHWASHER_TYPES),
        default_counts=DISHWASHER_CONFIG.counts,
        sample=lambda rng, preset, counts: DISHWASHER_CONFIG,
        build=lambda config, preset: dishwasher_game(),
        values=_values,
        true_hypothesis=_true_hypothesis,
        single_configuration=True,
    )


def _space_fortress() -> Domain:
    from study.domains import space_fortress as tsf

    return Domain(
        name="space-fortress",
        presets=PRESETS,
        default_preset="paper",
        type_names=tuple(tsf.ACTIONS[a] for a in tsf.TASK_ACTIONS),
        default_counts=(),
        sample=lambda rng, preset, counts: tsf.sample_configuration(rng),
        build=lambda config, preset: tsf.space_fortress_game(config),
        values=_values,
        true_hypothesis=_true_hypothesis,
    )


def _figure_11() -> Domain:
    from study.domains import space_fortress as tsf

    return replace(
        _space_fortress(),
        name="space-fortress-figure-11",
        sample=lambda rng, preset, counts: tsf.FIGURE_11_CONFIG,
        build=lambda config, preset: tsf.figure_11_game(),
        single_configuration=True,
    )


DOMAINS: dict[str, Callable[[], Domain]] = {
    "declutter": _declutter,
    "dishwasher": _dishwasher,
    "space-fortress": _space_fortress,
    "space-fortress-figure-11": _figure_11,
}
"""Domain name -> a function building its ``Domain`` (imported only when used)."""


def get_domain(name: str) -> Domain:
    """The domain called ``name``; ``ValueError`` for an unknown or unavailable one."""
    try:
        loader = DOMAINS[name]
    except KeyError:
        raise ValueError(f"unknown domain {name!r}; choose one of {sorted(DOMAINS)}") from None
    return loader()


def configuration_from_mapping(entry: Mapping[str, Any], domain: Domain) -> DeclutterConfig:
    """One configuration of a ``--config-file``: values per type, counts, optional hypotheses.

    ``entry`` holds ``human_values`` and ``robot_values`` (one number per type, in the order of
    ``domain.type_names``), ``counts`` (objects per type) and optionally ``hypotheses`` (a list of
    candidate human value vectors that must contain ``human_values``; by default the distinct
    permutations of ``human_values``, as in section 5). ``ValueError`` on anything else.
    """
    if not domain.accepts_config_file:
        raise ValueError(f"the {domain.name} domain does not take configurations from a file")
    if not isinstance(entry, Mapping):
        raise ValueError(f"a configuration must be a JSON object, got {type(entry).__name__}")
    known = {"human_values", "robot_values", "counts", "hypotheses"}
    unknown = sorted(set(entry) - known)
    if unknown:
        raise ValueError(f"unknown configuration fields {unknown}; expected {sorted(known)}")
    missing = sorted({"human_values", "robot_values", "counts"} - set(entry))
    if missing:
        raise ValueError(f"configuration is missing {missing}")
    n_types = len(domain.type_names)

    def vector(name: str, value: Any, kind: type) -> tuple[Any, ...]:
        if not isinstance(value, list) or len(value) != n_types:
            raise ValueError(f"{name} must list {n_types} numbers ({', '.join(domain.type_names)})")
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            raise ValueError(f"{name} must hold numbers, got {value}")
        if kind is int and not all(float(v).is_integer() for v in value):
            raise ValueError(f"{name} must hold whole numbers, got {value}")
        return tuple(kind(v) for v in value)

    human = vector("human_values", entry["human_values"], float)
    robot = vector("robot_values", entry["robot_values"], float)
    counts = vector("counts", entry["counts"], int)
    if not all(math.isfinite(v) for v in human + robot):
        raise ValueError("values must be finite")
    if any(c < 0 for c in counts) or sum(counts) == 0:
        raise ValueError(f"counts must be non-negative with at least one object, got {list(counts)}")
    raw_hypotheses = entry.get("hypotheses")
    if raw_hypotheses is None:
        hypotheses = distinct_permutations(human)
    else:
        if not isinstance(raw_hypotheses, list) or not raw_hypotheses:
            raise ValueError("hypotheses must be a non-empty list of value vectors")
        hypotheses = tuple(dict.fromkeys(vector("a hypothesis", h, float) for h in raw_hypotheses))
        if human not in hypotheses:
            raise ValueError("hypotheses must include human_values (the human's true values)")
    return DeclutterConfig(human_values=human, robot_values=robot, counts=counts, hypotheses=hypotheses)


# -- experiments ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Experiment:
    """One simulated experiment of the paper.

    ``robot_betas`` are the robots' ``β`` the experiment sweeps whatever the preset says; ``None``
    takes the preset's one value.
    """

    name: str
    figure: str
    claim: str
    domain: str
    robots: tuple[str, ...]
    humans: tuple[str, ...]
    betas: tuple[float, ...]
    configs: int
    rounds: int
    lambdas: tuple[float, ...] = (PAPER_LAMBDA,)
    robot_betas: tuple[float, ...] | None = None


_ALL_ROBOTS = ("baisl", "bal", "pragped", "maxent")
_ALL_HUMANS = ("optimistic", "expected", "pedagogic")
_BAPL_ROBOTS = ("bapl", "baisl", "bal")
FIGURE_ROBOT_BETAS = (1.0, 5.0)
"""The robots' ``β`` of every figure experiment: the paper's 1 and the authors' code's 5."""

EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "figure2",
            "Figure 2",
            "rational humans: BaL and BaISL reach optimal in later rounds with the optimistic and "
            "expected humans; Prag-Ped is best only with the pedagogic human",
            "declutter",
            _ALL_ROBOTS,
            _ALL_HUMANS,
            (INF,),
            100,
            6,
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "figure3",
            "Figure 3",
            "Boltzmann humans (β = 1): BaISL pays in the first rounds, then matches or beats BaL; "
            "Prag-Ped is best only with the pedagogic human",
            "declutter",
            _ALL_ROBOTS,
            _ALL_HUMANS,
            (1.0,),
            100,
            6,
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "figures2-3",
            "Figures 2 and 3",
            "the full decluttering grid: both human β of Figures 2 and 3 in one run",
            "declutter",
            _ALL_ROBOTS,
            _ALL_HUMANS,
            (INF, 1.0),
            100,
            6,
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "figure6",
            "Figure 6",
            "dishwasher example: with information gain the team ends 3 points higher",
            "dishwasher",
            ("bal", "baisl"),
            ("optimistic",),
            (INF,),
            1,
            1,
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "figure7",
            "Figure 7",
            "λ from 0.6 to 1.0 with the β = 1 optimistic human: BaISL and BaL unaffected, Prag-Ped "
            "drops slightly at λ = 1",
            "declutter",
            ("baisl", "bal", "pragped"),
            ("optimistic",),
            (1.0,),
            50,
            6,
            lambdas=(0.6, 0.7, 0.8, 0.9, 1.0),
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "figure8",
            "Figure 8",
            "true human β 1, 2.5, 5, 15 (the paper's robots at β 1): BaISL, BaL and Prag-Ped unaffected",
            "declutter",
            ("baisl", "bal", "pragped"),
            ("optimistic",),
            (1.0, 2.5, 5.0, 15.0),
            50,
            6,
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "figure9",
            "Figure 9",
            "Team Space Fortress, rational humans: BaISL beats BaL and MaxEnt with every human; "
            "Prag-Ped is best with the pedagogic human",
            "space-fortress",
            (*_ALL_ROBOTS, "wait"),
            _ALL_HUMANS,
            (INF,),
            20,
            3,
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "figure10",
            "Figure 10",
            "Team Space Fortress, β = 1 humans: after 3 rounds BaISL beats BaL with the optimistic "
            "and expected humans; Prag-Ped is best with the pedagogic human",
            "space-fortress",
            (*_ALL_ROBOTS, "wait"),
            _ALL_HUMANS,
            (1.0,),
            20,
            3,
            robot_betas=FIGURE_ROBOT_BETAS,
        ),
        Experiment(
            "bapl",
            "BaPL (beyond the paper)",
            "decluttering: BaPL, planning over the round and the rounds after in belief space, "
            "against BaISL and BaL, per round and over the whole game (paired.csv)",
            "declutter",
            _BAPL_ROBOTS,
            _ALL_HUMANS,
            (INF, 1.0),
            100,
            6,
        ),
        Experiment(
            "bapl-space-fortress",
            "BaPL (beyond the paper)",
            "Team Space Fortress: BaPL against BaISL and BaL, per round and over the whole game",
            "space-fortress",
            _BAPL_ROBOTS,
            _ALL_HUMANS,
            (INF, 1.0),
            100,
            3,
        ),
        Experiment(
            "bapl-figure11",
            "BaPL in Figure 11",
            "the Figure 11 scenario: does BaPL wait first and learn, where BaL goes for the bait?",
            "space-fortress-figure-11",
            _BAPL_ROBOTS,
            _ALL_HUMANS,
            (INF, 1.0),
            1,
            3,
        ),
    )
}
"""The named experiments: one per simulated figure of the paper, then BaPL's (beyond the paper)."""


def get_experiment(name: str) -> Experiment:
    """The experiment called ``name``; ``ValueError`` for an unknown one."""
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise ValueError(f"unknown experiment {name!r}; choose one of {sorted(EXPERIMENTS)}") from None


def custom_experiment() -> Experiment:
    """The starting point of a run without ``--experiment``: every registered robot and human."""
    return Experiment(
        "custom",
        "-",
        "a run built from the options",
        "declutter",
        tuple(ROBOTS),
        tuple(HUMANS),
        (INF,),
        100,
        6,
    )


# -- settings ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Settings:
    """One fully resolved run: what is played, under which rewards and robot settings.

    ``configs`` counts the random configurations; with ``given`` (configurations from a file)
    it is their number. ``counts`` is the objects per type at the start of a round.
    ``robot_betas`` are the robots' ``β`` swept (each robot plays at each); ``metric`` is one of
    ``METRICS``; ``pedagogic_model`` and ``pragped_lookahead`` (``None``: exact) define the
    Prag-Ped solution that the Prag-Ped robot and the pedagogic human share (``study.pedagogy``).
    """

    experiment: str
    domain: str
    preset: str
    robots: tuple[str, ...]
    humans: tuple[str, ...]
    betas: tuple[float, ...]
    lambdas: tuple[float, ...]
    configs: int
    rounds: int
    seed: int
    robot_betas: tuple[float, ...]
    info_gain_weight: float
    learning_starts_round: int
    humans_may_noop: bool
    counts: tuple[int, ...]
    given: tuple[DeclutterConfig, ...] = ()
    metric: str = "optimum"
    pedagogic_model: str = "conditioned"
    pragped_lookahead: int | None = DEFAULT_LOOKAHEAD


METRICS = ("optimum", "baseline")
"""``optimum``: the paper's % of optimal; ``baseline``: the share of the gap from always waiting to it."""

BASELINE_ROBOT = "wait"
"""The robot the ``baseline`` metric measures against."""


def settings_for(
    experiment: Experiment, *, preset: str | None = None, seed: int = 0, **overrides: Any
) -> Settings:
    """The settings of ``experiment`` under ``preset``, with any field replaced by ``overrides``.

    The robot settings (``robot_betas``, ``info_gain_weight``, ``learning_starts_round``,
    ``humans_may_noop``) come from the preset unless the experiment fixes them or an override
    names them. ``ValueError`` for an unknown domain, preset or field.
    """
    domain = get_domain(overrides.get("domain", experiment.domain))
    chosen = domain.default_preset if preset is None else preset
    if chosen not in domain.presets:
        raise ValueError(
            f"the {domain.name} domain has no preset {chosen!r}; choose one of {sorted(domain.presets)}"
        )
    rewards = domain.presets[chosen]
    settings = Settings(
        experiment=experiment.name,
        domain=domain.name,
        preset=chosen,
        robots=experiment.robots,
        humans=experiment.humans,
        betas=experiment.betas,
        lambdas=experiment.lambdas,
        configs=experiment.configs,
        rounds=experiment.rounds,
        seed=seed,
        robot_betas=(rewards.robot_beta,) if experiment.robot_betas is None else experiment.robot_betas,
        info_gain_weight=rewards.info_gain_weight,
        learning_starts_round=rewards.learning_starts_round,
        humans_may_noop=rewards.humans_may_noop,
        counts=domain.default_counts,
    )
    try:
        settings = replace(settings, **overrides)
    except TypeError as error:
        raise ValueError(f"unknown setting: {error}") from None
    if settings.given:
        settings = replace(settings, configs=len(settings.given))
    return settings


def _check_names(kind: str, names: Sequence[str], registry: Mapping[str, object]) -> None:
    if not names:
        raise ValueError(f"name at least one {kind}")
    for name in names:
        if name not in registry:
            raise ValueError(f"unknown {kind} {name!r}; choose one of {sorted(registry)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{kind} {repeated[0]!r} is listed twice")


def _check_numbers(kind: str, values: Sequence[float], check: Callable[[float], None]) -> None:
    if not values:
        raise ValueError(f"give at least one {kind}")
    for value in values:
        check(value)
    if len(set(values)) != len(values):
        raise ValueError(f"a {kind} is listed twice: {list(values)}")


def check_settings(settings: Settings) -> dict[str, str]:
    """Validate ``settings`` completely, before any game is played; return the robots' labels.

    Besides the ranges of every number, it builds the first configuration's game and every
    robot and human on it, so that parameters a robot refuses are reported now. Raises
    ``ValueError`` with a one-line message; returns ``{robot name: label}`` (e.g. ``BaISL``).
    """
    domain = get_domain(settings.domain)
    if settings.preset not in domain.presets:
        raise ValueError(f"the {domain.name} domain has no preset {settings.preset!r}")
    _check_names("robot", settings.robots, ROBOTS)
    _check_names("human model", settings.humans, HUMANS)
    _check_numbers("human beta", settings.betas, lambda b: check_beta(b, allow_infinite=True))
    _check_numbers("lambda", settings.lambdas, check_lambda)
    _check_numbers("robot beta", settings.robot_betas, lambda b: check_beta(b, allow_infinite=False))
    if settings.metric not in METRICS:
        raise ValueError(f"unknown metric {settings.metric!r}; choose one of {list(METRICS)}")
    check_pedagogic_model(settings.pedagogic_model)
    if settings.pragped_lookahead is not None and settings.pragped_lookahead < 0:
        raise ValueError(f"the Prag-Ped lookahead must be 'exact' or >= 0, got {settings.pragped_lookahead}")
    if not (settings.info_gain_weight >= 0 and math.isfinite(settings.info_gain_weight)):
        raise ValueError(
            f"the information-gain weight must be finite and >= 0, got {settings.info_gain_weight}"
        )
    for name, value, low in (
        ("configurations", settings.configs, 1),
        ("rounds", settings.rounds, 1),
        ("seed", settings.seed, 0),
        ("learning-starts round", settings.learning_starts_round, 0),
    ):
        if value < low:
            raise ValueError(f"the number of {name} must be at least {low}, got {value}")
    if domain.single_configuration and settings.configs != 1:
        raise ValueError(f"the {domain.name} domain is a single configuration; got {settings.configs}")
    if settings.given and not domain.accepts_config_file:
        raise ValueError(f"the {domain.name} domain does not take configurations from a file")
    if not domain.default_counts:
        if settings.counts:
            raise ValueError(f"the {domain.name} domain has no object counts")
    elif len(settings.counts) != len(domain.type_names) or any(c < 0 for c in settings.counts):
        raise ValueError(
            f"counts must give {len(domain.type_names)} non-negative numbers "
            f"({', '.join(domain.type_names)}), got {list(settings.counts)}"
        )
    elif sum(settings.counts) == 0:
        raise ValueError("counts must put at least one object on the table")
    games = [(domain.build(c, domain.presets[settings.preset]), c) for c in configurations(settings)]
    for index, (game, config) in enumerate(games):
        check_scorable(settings, game, domain.true_hypothesis(config), index)
    game, config = games[0]
    theta = domain.true_hypothesis(config)
    labels = {}
    for robot_beta in settings.robot_betas:
        shared = shared_parameters(game, settings, robot_beta)
        for robot_name, lam in itertools.product(settings.robots, settings.lambdas):
            parameters = robot_parameters(robot_name, settings, lam, robot_beta, shared)
            labels[robot_name] = make_robot(
                robot_name, game, seed=0, interaction_rounds=settings.rounds, **parameters
            ).name
        for human_name, beta in itertools.product(settings.humans, settings.betas):
            parameters = human_parameters(human_name, settings, robot_beta, shared)
            make_human(human_name, game, theta, beta=beta, may_noop=settings.humans_may_noop, **parameters)
    return labels


def check_scorable(settings: Settings, game: ICPLGame, theta: int, index: int) -> None:
    """Raise ``ValueError`` unless the run's metric can score every round of configuration ``index``.

    ``optimum`` needs ``R* + c > 0``. ``baseline`` needs ``R* > B`` for the return ``B`` of any
    round with a robot that always waits; it holds for every such round when it holds for the best
    one, ``optimal_return(game, theta, robot_action=No-Op)``, which is checked here.
    """
    optimum = optimal_return(game, theta)
    where = f"configuration {index + 1}"
    if settings.metric == "optimum" and not optimum + game.metric_offset > 0:
        raise ValueError(
            f"{where} cannot be scored: its optimum {optimum:g} (+ offset {game.metric_offset:g}) "
            "is not positive, so % of optimal is undefined (try --metric baseline)"
        )
    if settings.metric == "baseline":
        noop = game.robot_noop
        if noop is None or not game.available_robot[:, noop].all():
            raise ValueError(f"{where} cannot be scored against a robot that always waits: it has no No-Op")
        waiting = optimal_return(game, theta, robot_action=noop)
        if not optimum > waiting:
            raise ValueError(
                f"{where} cannot be scored against the baseline: a robot that always waits can reach "
                f"the optimum {optimum:g}"
            )


def _accepted(factory: Callable[..., Any], candidates: Mapping[str, Any]) -> dict[str, Any]:
    accepted = inspect.signature(factory).parameters
    return {key: value for key, value in candidates.items() if key in accepted}


SHARED_CACHES = ("solution", "fits")
"""The parameters ``shared_parameters`` builds: caches that change no result, only the time it takes."""


def shared_parameters(
    game: ICPLGame, settings: Settings, robot_beta: float, fit_store: MaxEntFitStore | None = None
) -> dict[str, Any]:
    """What the players of one configuration share at one robot ``β``: the ``solution`` and MaxEnt's ``fits``.

    The Prag-Ped robot and the pedagogic human reason with the same pragmatic-pedagogic solution
    (built for the robots' ``β`` and the run's ``pedagogic_model``); the MaxEnt robots share their
    fits (with the factory's defaults) through ``fit_store``, with every game of the same structure
    the store has served (a new store when none is given). Both are caches of pure functions of
    what the players read of the game, so sharing them only saves time. Each is built only when
    a robot or human takes it.
    """
    takers = [ROBOTS[r] for r in settings.robots] + [HUMANS[h] for h in settings.humans]
    taken = {name for f in takers for name in inspect.signature(f).parameters}
    shared: dict[str, Any] = {}
    if "solution" in taken:
        lookahead, model = settings.pragped_lookahead, settings.pedagogic_model
        shared["solution"] = PragPedSolution(game, robot_beta, lookahead, model)
    if "fits" in taken:
        shared["fits"] = (MaxEntFitStore() if fit_store is None else fit_store).fits(game)
    return shared


PRAGPED = "pragped"
"""The registry's name of the Prag-Ped robot, the one robot ``pragped_lookahead`` is for."""


def robot_parameters(
    name: str, settings: Settings, lam: float, robot_beta: float, shared: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The settings robot ``name`` takes, by the keyword arguments its factory accepts.

    Candidates are ``lam``, ``beta`` (the robot's ``β``), ``info_gain_weight``,
    ``learning_starts_round``, ``pedagogic_model``, ``lookahead`` (Prag-Ped's) and the ``shared``
    objects; a robot without an information-gain term (BaL) gets no weight, one without ``λ``
    (Prag-Ped) no ``λ``. ``pragped_lookahead`` is Prag-Ped's alone: BaPL's ``lookahead`` counts
    levels of another search and keeps its own default.
    """
    candidates = {
        "lam": lam,
        "beta": robot_beta,
        "info_gain_weight": settings.info_gain_weight,
        "learning_starts_round": settings.learning_starts_round,
        "pedagogic_model": settings.pedagogic_model,
        **({"lookahead": settings.pragped_lookahead} if name == PRAGPED else {}),
        **(shared or {}),
    }
    return _accepted(ROBOTS[name], candidates)


def human_parameters(
    name: str, settings: Settings, robot_beta: float, shared: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The extra settings human model ``name`` takes: the robots' ``β`` as ``model_beta`` and ``shared``.

    The pedagogic human models the Prag-Ped robot, so its model's ``β`` is the robots' and its
    reading the run's ``pedagogic_model``.
    """
    candidates = {
        "model_beta": robot_beta,
        "pedagogic_model": settings.pedagogic_model,
        "lookahead": settings.pragped_lookahead,
        **(shared or {}),
    }
    return _accepted(HUMANS[name], candidates)


# -- running ----------------------------------------------------------------------------------


def format_beta(beta: float) -> str:
    """``β`` as written in results: ``inf`` or the shortest decimal (``1``, ``2.5``)."""
    return "inf" if math.isinf(beta) else f"{beta:g}"


def _label(text: str) -> int:
    return zlib.crc32(text.encode())


def _sequence(seed: int, index: int, *labels: str) -> np.random.SeedSequence:
    return np.random.SeedSequence([seed, index, *(_label(label) for label in labels)])


def game_stream(seed: int, index: int, human: str, beta: float) -> np.random.SeedSequence:
    """The stream of configuration ``index``'s games with ``human`` at ``β``, the same for every robot."""
    return _sequence(seed, index, "game", human, format_beta(beta))


def robot_seed(seed: int, index: int, robot: str) -> int:
    """The tie-breaking seed of robot ``robot`` in configuration ``index``."""
    return int(_sequence(seed, index, "robot", robot).generate_state(1)[0])


def configurations(settings: Settings, *, stop: int | None = None) -> tuple[Any, ...]:
    """Configurations ``0 .. stop - 1`` of the run (all of them by default).

    Given configurations are returned as they are; random ones are drawn each from its own
    generator seeded by ``(seed, index)``.
    """
    count = settings.configs if stop is None else min(stop, settings.configs)
    if settings.given:
        return settings.given[:count]
    domain = get_domain(settings.domain)
    preset = domain.presets[settings.preset]
    return tuple(
        domain.sample(np.random.default_rng(_sequence(settings.seed, i)), preset, settings.counts)
        for i in range(count)
    )


@dataclass(frozen=True)
class GameRow:
    """One round of one game: which game, its team return, the configuration's optimum and the metric.

    ``steps`` is the round's length and ``stalled`` whether it was cut at the horizon before the
    task was done. ``decisions`` counts the robot's decisions and ``departures`` those its
    information-gain term changed (``Decision.departs``; ``None`` for a robot without one).
    ``baseline`` is the always-wait robot's return in the same round under the ``baseline``
    metric, else ``None``; ``fraction`` is the run's metric.
    """

    config: int
    robot: str
    human: str
    beta: float
    robot_beta: float
    lam: float
    round: int
    team_return: float
    optimum: float
    fraction: float
    steps: int
    stalled: bool
    departures: int | None
    baseline: float | None = None


@dataclass(frozen=True)
class ConfigurationResult:
    """Every game of one configuration, with the configuration's values per type."""

    index: int
    human_values: tuple[float, ...]
    robot_values: tuple[float, ...]
    rows: tuple[GameRow, ...]


def _plain(parameters: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    """The parameters that make a player what it is: all but the shared caches (``shared_parameters``)."""
    return tuple(sorted((k, v) for k, v in parameters.items() if k not in SHARED_CACHES))


def _rows(
    key: tuple[int, str, str, float, float, float],
    result: InteractionResult,
    baseline: InteractionResult | None,
) -> list[GameRow]:
    """One ``GameRow`` per round of ``result``, scored by ``fraction_of_optimal`` or against ``baseline``."""
    index, robot, human, beta, robot_beta, lam = key
    rows = []
    for r, played in enumerate(result.rounds):
        if baseline is None:
            fraction, base = (
                fraction_of_optimal(played.team_return, result.optimum, offset=result.metric_offset),
                None,
            )
        else:
            base = baseline.rounds[r].team_return
            fraction = fraction_of_baseline_gap(played.team_return, result.optimum, base)
        departs = [record.decision.departs for record in played.steps]
        departures = None if any(d is None for d in departs) else sum(bool(d) for d in departs)
        rows.append(
            GameRow(
                *(index, robot, human, beta, robot_beta, lam, r + 1),
                team_return=played.team_return,
                optimum=result.optimum,
                fraction=float(fraction),
                steps=len(played.steps),
                stalled=not played.ended,
                departures=departures,
                baseline=base,
            )
        )
    return rows


def run_configuration(
    settings: Settings, index: int, config: Any, fit_store: MaxEntFitStore | None = None
) -> ConfigurationResult:
    """Play every robot x human x ``β`` x robot ``β`` x ``λ`` game of configuration ``index``.

    Each game lasts ``rounds`` rounds, numbered from 1. A robot that takes neither ``β`` nor
    anything else that differs between robot ``β`` values (MaxEnt), paired with a human that does
    not model the robot, plays the same game at every robot ``β``: it is played once and its rows
    repeated. Under the ``baseline`` metric the always-wait robot plays every human too. The
    MaxEnt robots' fits come from ``fit_store`` (``shared_parameters``): one store kept across
    the configurations a process plays fits each round sequence once for all of them. The
    result depends only on ``settings``, ``index`` and ``config``, whatever the store holds.
    """
    domain = get_domain(settings.domain)
    game = domain.build(config, domain.presets[settings.preset])
    theta = domain.true_hypothesis(config)
    played: dict[tuple[Any, ...], InteractionResult] = {}
    fit_store = MaxEntFitStore() if fit_store is None else fit_store

    def play(
        robot_name: str,
        robot_kwargs: dict[str, Any],
        human_name: str,
        beta: float,
        human_kwargs: dict[str, Any],
    ) -> InteractionResult:
        key = (robot_name, _plain(robot_kwargs), human_name, beta, _plain(human_kwargs))
        if key not in played:
            human = make_human(
                human_name, game, theta, beta=beta, may_noop=settings.humans_may_noop, **human_kwargs
            )
            robot = make_robot(
                robot_name,
                game,
                seed=robot_seed(settings.seed, index, robot_name),
                interaction_rounds=settings.rounds,
                **robot_kwargs,
            )
            stream = game_stream(settings.seed, index, human_name, beta)
            played[key] = interact(
                game, theta, robot, human, rounds=settings.rounds, rng=np.random.default_rng(stream)
            )
        return played[key]

    rows: list[GameRow] = []
    by_robot_beta = {b: shared_parameters(game, settings, b, fit_store) for b in settings.robot_betas}
    for human_name, beta in itertools.product(settings.humans, settings.betas):
        for robot_beta in settings.robot_betas:
            shared = by_robot_beta[robot_beta]
            human_kwargs = human_parameters(human_name, settings, robot_beta, shared)
            baseline = None
            if settings.metric == "baseline":
                wait_kwargs = robot_parameters(BASELINE_ROBOT, settings, PAPER_LAMBDA, robot_beta, shared)
                baseline = play(BASELINE_ROBOT, wait_kwargs, human_name, beta, human_kwargs)
            for robot_name, lam in itertools.product(settings.robots, settings.lambdas):
                robot_kwargs = robot_parameters(robot_name, settings, lam, robot_beta, shared)
                result = play(robot_name, robot_kwargs, human_name, beta, human_kwargs)
                rows.extend(_rows((index, robot_name, human_name, beta, robot_beta, lam), result, baseline))
    human_values, robot_values = domain.values(config)
    return ConfigurationResult(index, human_values, robot_values, tuple(rows))


SummaryKey = tuple[str, str, float, float, float, int]
"""``(robot, human, β, robot β, λ, round)``: one cell of a run's summary."""


def _key(row: GameRow) -> SummaryKey:
    return (row.robot, row.human, row.beta, row.robot_beta, row.lam, row.round)


def _cells(settings: Settings) -> Iterator[SummaryKey]:
    """Every summary cell, ordered as the settings list robots, humans, ``β``, robot ``β``, ``λ``, rounds."""
    return itertools.product(
        settings.robots,
        settings.humans,
        settings.betas,
        settings.robot_betas,
        settings.lambdas,
        range(1, settings.rounds + 1),
    )


def _mean_and_sem(values: Sequence[float]) -> tuple[float, float | None]:
    n = len(values)
    sem = float(np.std(values, ddof=1) / math.sqrt(n)) if n > 1 else None
    return float(np.mean(values)), sem


@dataclass(frozen=True)
class SummaryRow:
    """The metric of one robot, human, ``β``, robot ``β``, ``λ`` and round over configurations.

    ``sem`` is the standard error of the mean (sample standard deviation over ``sqrt(n)``);
    ``None`` when ``n == 1``. ``stalled`` is the share of those rounds cut at the horizon before
    the task was done. ``departed`` is the share of the rounds in which the robot's information-
    gain term changed at least one of its decisions, and ``departures`` the share of its decisions
    it changed (``None`` for a robot without such a term).
    """

    robot: str
    human: str
    beta: float
    robot_beta: float
    lam: float
    round: int
    mean: float
    sem: float | None
    n: int
    stalled: float
    departed: float | None = None
    departures: float | None = None


def summarize(settings: Settings, results: Sequence[ConfigurationResult]) -> tuple[SummaryRow, ...]:
    """Mean and standard error of the metric per cell, ordered as the settings list them."""
    groups: dict[SummaryKey, list[GameRow]] = {}
    for result in results:
        for row in result.rows:
            groups.setdefault(_key(row), []).append(row)
    summary = []
    for cell in _cells(settings):
        rows = groups.get(cell)
        if not rows:
            continue
        mean, sem = _mean_and_sem([row.fraction for row in rows])
        stalled = sum(row.stalled for row in rows) / len(rows)
        departed = departures = None
        if all(row.departures is not None for row in rows):
            departed = sum(bool(row.departures) for row in rows) / len(rows)
            departures = sum(row.departures or 0 for row in rows) / sum(row.steps for row in rows)
        summary.append(SummaryRow(*cell, mean, sem, len(rows), stalled, departed, departures))
    return tuple(summary)


# -- paired comparisons -----------------------------------------------------------------------

WHOLE_GAME = 0
"""The ``round`` of a paired row over the whole game (the mean over a game's rounds)."""


@dataclass(frozen=True)
class PairedRow:
    """``robot`` minus ``versus`` in the run's metric, taken configuration by configuration.

    The two robots of a row met the same configurations and the same stream of human choices
    (common random numbers, see the module docstring), so the difference per configuration is
    the effect of the robot alone. ``robot`` is listed before ``versus`` in the settings.
    ``round`` is 1-based, or ``WHOLE_GAME`` for the mean over a game's rounds. ``differ`` counts
    the configurations in which the two returns differ (in that round, or in any round for the
    whole game); ``sem`` is ``None`` when ``n == 1``.
    """

    robot: str
    versus: str
    human: str
    beta: float
    robot_beta: float
    lam: float
    round: int
    mean: float
    sem: float | None
    n: int
    differ: int


def paired_summary(settings: Settings, results: Sequence[ConfigurationResult]) -> tuple[PairedRow, ...]:
    """Every two robots, each against those listed after it, per human, ``β``, robot ``β``, ``λ``, round."""
    by_game = {(row.config, *_key(row)): row for result in results for row in result.rows}
    configs = sorted({result.index for result in results})
    rounds = range(1, settings.rounds + 1)
    out = []
    for robot, versus in itertools.combinations(settings.robots, 2):
        cells = itertools.product(settings.humans, settings.betas, settings.robot_betas, settings.lambdas)
        for human, beta, robot_beta, lam in cells:
            per_round: dict[int, list[float]] = {r: [] for r in (WHOLE_GAME, *rounds)}
            differ = dict.fromkeys(per_round, 0)
            for c in configs:
                pairs = [
                    (
                        by_game.get((c, robot, human, beta, robot_beta, lam, r)),
                        by_game.get((c, versus, human, beta, robot_beta, lam, r)),
                    )
                    for r in rounds
                ]
                if not all(a is not None and b is not None for a, b in pairs):
                    continue
                played = [(a, b) for a, b in pairs if a is not None and b is not None]
                for r, (a, b) in zip(rounds, played, strict=True):
                    per_round[r].append(a.fraction - b.fraction)
                    differ[r] += a.team_return != b.team_return
                per_round[WHOLE_GAME].append(float(np.mean([a.fraction - b.fraction for a, b in played])))
                differ[WHOLE_GAME] += any(a.team_return != b.team_return for a, b in played)
            for r, values in per_round.items():
                if values:
                    mean, sem = _mean_and_sem(values)
                    cell = (robot, versus, human, beta, robot_beta, lam, r)
                    out.append(PairedRow(*cell, mean, sem, len(values), differ[r]))
    return tuple(out)
