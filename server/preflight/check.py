"""The whole pre-flight of a study file: simulate, measure, decide the warnings.

``run_check`` is what ``icpl check-study`` runs; it returns a ``Preflight`` that
``server.preflight.outputs`` writes. The server refuses nothing because of it: a pre-flight is
advice to the experimenter, recorded with the study file's hash.
"""

from __future__ import annotations

import math
import os
import resource
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime

import numpy as np

from server.definition.loader import LoadedStudy
from server.definition.schema import StudyDefinition
from server.preflight import cost, measures, power, timing
from server.preflight.play import ParticipantResult
from server.preflight.runner import Task, Workers
from server.preflight.sessions import (
    NOISY,
    TRAINING_ATTEMPTS,
    SimulatedHuman,
    SimulatedParticipant,
    simulated_participants,
)
from server.services.assignment import square_orders
from server.services.games import task_game

DEFAULT_SIMULATED = 20
"""Simulated participants per simulated human, rounded up to a multiple of the Latin-square rows."""
DEFAULT_PLANNED = 24
"""The planned sample size when the study file's ``[analysis]`` gives none (a placeholder)."""
COMPARED_PER_ROW = 2
"""Simulated participants per Latin-square row (and human) whose partners are compared counterfactually."""
COST_PARTICIPANTS = 2
"""Simulated sessions whose every decision is timed through the server's ``steps.decide``."""
STEP_LIMIT_SHARE = 0.10
"""A partner whose rounds end at the step limit more often than this, with some human, is warned of."""
TIME_TOLERANCE = 0.25
"""The simulated median session may differ from ``estimated_minutes`` by this fraction before a warning."""
SLOW_DECISION_MS = 1000.0
"""A partner whose 95th-percentile decision takes longer makes participants wait; warned of."""


@dataclass(frozen=True)
class CheckOptions:
    """How to run a pre-flight.

    Attributes:
        planned: the planned number of participants (power and the detectable effect).
        simulated: simulated participants per simulated human.
        compared: of these, how many are compared counterfactually (distinguishability).
        humans: the simulated humans.
        seed: the run's seed.
        workers: processes.
        database_url: a database whose stored sessions give the pace (``None``: the default pace).
    """

    planned: int
    simulated: int
    compared: int
    humans: tuple[SimulatedHuman, ...]
    seed: int = 0
    workers: int = 1
    database_url: str | None = None


def square_rows(study: LoadedStudy) -> int:
    """The Latin square's rows (1 under the ``random`` scheme): sample sizes come in multiples of it."""
    if study.definition.counterbalancing.scheme == "random":
        return 1
    return len(square_orders(study.definition))


def default_options(
    study: LoadedStudy,
    humans: tuple[SimulatedHuman, ...],
    *,
    planned: int | None = None,
    simulated: int | None = None,
    seed: int = 0,
    workers: int = 1,
    database_url: str | None = None,
) -> CheckOptions:
    """Options with this study's defaults; the simulated participants rounded up to whole Latin squares."""
    rows = square_rows(study)
    count = math.ceil((simulated or DEFAULT_SIMULATED) / rows) * rows
    return CheckOptions(
        planned=planned or study.definition.analysis.participants or DEFAULT_PLANNED,
        simulated=count,
        compared=min(count, COMPARED_PER_ROW * rows),
        humans=humans,
        seed=seed,
        workers=workers,
        database_url=database_url,
    )


@dataclass(frozen=True)
class Finding:
    """A warning: what kind, and the sentence that says it with its reason."""

    kind: str
    text: str


@dataclass(frozen=True)
class Machine:
    """Where and how fast the pre-flight ran."""

    cores: int
    load_before: tuple[float, float, float]
    load_after: tuple[float, float, float]
    wall_seconds: float
    cpu_seconds: float
    """This process's CPU time and that of every task on the workers (their start-up not counted)."""
    workers: int


@dataclass(frozen=True)
class Preflight:
    """Everything a pre-flight found."""

    study_name: str
    study_version: str
    study_hash: str
    created_at: str
    options: CheckOptions
    partners: tuple[tuple[str, str, str], ...]
    rounds: int
    horizon: int
    contrasts: tuple[tuple[str, str], ...]
    alpha: float
    target_power: float
    margin: float
    outcome: str
    outcomes: list[measures.OutcomeRow]
    pairs: list[measures.PairRow]
    same: list[tuple[str, str]]
    training: list[measures.TrainingRow]
    power: list[power.PowerRow]
    pace: timing.Pace
    pace_note: str
    times: list[timing.TimeRow]
    cost: list[cost.CostRow]
    per_core: tuple[float, float]
    machine: Machine
    findings: list[Finding] = field(default_factory=list)

    def verdict(self) -> str:
        """The one-line verdict ``icpl serve`` prints."""
        head = f"{self.study_name} {self.study_version} (sha256 {self.study_hash[:12]}, {self.created_at})"
        if not self.findings:
            return f"pre-flight of {head}: no warnings"
        kinds = ", ".join(f"{n} {k}" for k, n in _count(f.kind for f in self.findings).items())
        return f"pre-flight of {head}: {len(self.findings)} warning(s) ({kinds})"


def _count(kinds: Iterable[str]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for kind in kinds:
        counts[kind] = counts.get(kind, 0) + 1
    return counts


def _outcome_values(result: ParticipantResult, key: str, outcome: str) -> float | None:
    partner = next((p for p in result.partners if p.key == key), None)
    if partner is None or not partner.pct_optimal:
        return None
    return partner.pct_optimal[-1] if outcome == "final" else float(np.mean(partner.pct_optimal))


def power_rows(
    study: LoadedStudy, results: tuple[ParticipantResult, ...], options: CheckOptions
) -> list[power.PowerRow]:
    """Power of every planned contrast under every simulated human (see ``server.preflight.power``)."""
    analysis = study.definition.analysis
    contrasts = study.definition.planned_contrasts()
    rng = np.random.default_rng([options.seed, 1])
    rows = []
    for human in options.humans:
        mine = [r for r in results if r.human == human]
        for a, b in contrasts:
            by_row: dict[int | None, list[float]] = {}
            for r in mine:
                x, y = _outcome_values(r, a, analysis.outcome), _outcome_values(r, b, analysis.outcome)
                if x is not None and y is not None:
                    by_row.setdefault(r.row, []).append(x - y)
            pools = [
                np.array(v) for _, v in sorted(by_row.items(), key=lambda kv: -1 if kv[0] is None else kv[0])
            ]
            rows.append(
                power.analyse(
                    a,
                    b,
                    human.label,
                    pools,
                    alpha=analysis.alpha,
                    contrasts=len(contrasts),
                    target=analysis.power,
                    planned=options.planned,
                    rng=rng,
                )
            )
    return rows


def _pace(database_url: str | None) -> tuple[timing.Pace, str]:
    if database_url is None:
        return timing.DEFAULT_PACE, "no database given (--database-url)"
    from server.db.engine import Database, create_db_engine

    database = Database(create_db_engine(database_url))
    try:
        with database.read() as session:
            pace, note = timing.stored_pace(session)
    finally:
        database.dispose()
    return (pace, note) if pace is not None else (timing.DEFAULT_PACE, note)


def run_check(
    study: LoadedStudy,
    options: CheckOptions,
    *,
    workers: Workers | None = None,
    on_done: Callable[[int], None] | None = None,
) -> Preflight:
    """Simulate the study, measure everything, and decide the warnings.

    ``workers`` (``options.workers`` new ones when ``None``) play the sessions; this process then
    times the decisions with the workers idle.
    ``on_done(n)`` is called as simulated sessions finish (``len(options.humans) *
    options.simulated`` in all): the progress bar.
    """
    if workers is None:
        with Workers(options.workers) as own:
            return run_check(study, options, workers=own, on_done=on_done)
    started, load_before = time.monotonic(), os.getloadavg()
    definition = study.definition
    people = simulated_participants(definition, options.simulated, options.seed)
    compared_ids = _compared(people, options.compared)
    tasks = [Task(p, h, p.index in compared_ids) for h in options.humans for p in people]
    finished = 0

    def count(_i: int, _result: ParticipantResult) -> None:
        nonlocal finished
        finished += 1
        if on_done is not None:
            on_done(finished)

    results = workers.run_tasks(study.source, tasks, count)
    keys = [p.key for p in definition.partners]
    rounds = definition.task.rounds_per_partner
    every_pair = [(a, b) for i, a in enumerate(keys) for b in keys[i + 1 :]]
    pair_rows = measures.pairs(results, every_pair, rounds)
    margin = definition.analysis.smallest_effect
    same = [
        (a, b)
        for a, b in every_pair
        if measures.practically_same([r for r in pair_rows if (r.a, r.b) == (a, b)], margin)
    ]
    pace, pace_note = _pace(options.database_url)
    by_human: dict[str, list[int]] = {}
    for r in results:
        by_human.setdefault(r.human.label, []).append(r.steps)
    # Timed with the workers idle, so that they do not contend with it (docs/experimenter.md, Cost).
    noisy = next((h for h in options.humans if h.beta == NOISY), options.humans[0])
    times = cost.decision_times(definition, people[:COST_PARTICIPANTS], noisy)
    cost_rows = cost.cost_rows(definition, times)
    horizon = task_game(definition, people[0].human_values, people[0].robot_values).horizon
    usage = resource.getrusage(resource.RUSAGE_SELF)
    preflight = Preflight(
        study_name=definition.study.name,
        study_version=definition.study.version,
        study_hash=study.hash,
        created_at=datetime.now(UTC).isoformat(timespec="seconds"),
        options=options,
        partners=tuple((p.key, p.robot, p.label) for p in definition.partners),
        rounds=rounds,
        horizon=horizon,
        contrasts=tuple(definition.planned_contrasts()),
        alpha=definition.analysis.alpha,
        target_power=definition.analysis.power,
        margin=margin,
        outcome=definition.analysis.outcome,
        outcomes=measures.outcomes(results, keys, rounds),
        pairs=pair_rows,
        same=same,
        training=measures.training(results),
        power=power_rows(study, results, options),
        pace=pace,
        pace_note=pace_note,
        times=timing.time_rows(definition, by_human, pace),
        cost=cost_rows,
        per_core=cost.participants_per_core(cost_rows, pace.step_s) if cost_rows else (math.nan, math.nan),
        machine=Machine(
            cores=os.cpu_count() or 1,
            load_before=load_before,
            load_after=os.getloadavg(),
            wall_seconds=time.monotonic() - started,
            cpu_seconds=usage.ru_utime + usage.ru_stime + workers.task_cpu_seconds,
            workers=options.workers,
        ),
    )
    preflight.findings.extend(findings(study, preflight))
    return preflight


def _compared(people: tuple[SimulatedParticipant, ...], count: int) -> set[int]:
    """The first ``count`` participants (they cycle through the Latin-square rows)."""
    return set(range(min(count, len(people))))


def _pct(x: float) -> str:
    return f"{100 * x:.0f}%"


def findings(study: LoadedStudy, pre: Preflight) -> list[Finding]:
    """The warnings of a pre-flight, each with its reason."""
    definition = study.definition
    analysis = definition.analysis
    out: list[Finding] = []
    for a, b in pre.same:
        rows = [r for r in pre.pairs if (r.a, r.b) == (a, b)]
        decisions = sum(r.decisions for r in rows)
        different = sum(r.different for r in rows)
        games = sum(r.games for r in rows)
        games_different = sum(r.games_different for r in rows)
        largest = max(abs(i.mean) for r in rows for i in r.difference)
        out.append(
            Finding(
                "same robot",
                f"{a} and {b} are practically the same robot on this layout: they choose differently in "
                f"{different} of {decisions} decisions ({games_different} of {games} games), yet their "
                f"teams' % of optimal differs by at most {largest:.1f} points in any round with any "
                "simulated human, and every 95% interval of the difference lies within "
                f"±{analysis.smallest_effect:g} points ([analysis] smallest_effect)",
            )
        )
    for key, _, _ in pre.partners:
        hits = [r for r in pre.outcomes if r.partner == key and r.step_limit_rate > STEP_LIMIT_SHARE]
        if hits:
            worst = max(hits, key=lambda r: r.step_limit_rate)
            out.append(
                Finding(
                    "step limit",
                    f"with {key}, rounds end at the step limit ({pre.horizon} steps) with objects left "
                    f"in more than {_pct(STEP_LIMIT_SHARE)} of games in {len(hits)} round(s) x human(s); "
                    f"at worst {_pct(worst.step_limit_rate)} (round {worst.round}, {worst.human} human)",
                )
            )
    for t in pre.training:
        if t.not_cleared:
            out.append(
                Finding(
                    "training",
                    f"the {t.human} human never cleared {t.task} in {t.not_cleared} of {t.sessions} "
                    f"sessions ({TRAINING_ATTEMPTS} attempts each); a participant acting like it would be "
                    "stuck there",
                )
            )
    out += _time_findings(definition, pre)
    for a, b in pre.contrasts:
        tried = [r for r in pre.power if (r.a, r.b) == (a, b)]
        small = [r for r in tried if abs(r.effect) < pre.margin]
        short = [
            r
            for r in tried
            if abs(r.effect) >= pre.margin and (r.needed is None or r.needed > pre.options.planned)
        ]
        parts = []
        if short:
            parts.append(
                f"{pre.options.planned} participants give less than power {analysis.power:g} under "
                f"{len(short)} of {len(tried)} simulated humans ("
                + "; ".join(
                    f"{r.human}: {r.effect:+.1f} points, power {r.power_at_planned:.2f}, needs "
                    + (f"> {power.MAX_PARTICIPANTS}" if r.needed is None else str(r.needed))
                    for r in short
                )
                + ")"
            )
        if small:
            parts.append(
                f"the simulated difference is smaller than the smallest effect of interest (±{pre.margin:g} "
                f"points) under {len(small)} of {len(tried)} simulated humans ("
                + ", ".join(f"{r.human}: {r.effect:+.1f}" for r in small)
                + "), so a study should expect no effect there"
            )
        if parts:
            out.append(Finding("power", f"contrast {a} - {b}: " + "; ".join(parts)))
    for c in pre.cost:
        if c.p95_ms > SLOW_DECISION_MS:
            out.append(
                Finding(
                    "cost",
                    f"{c.partner} takes {c.p95_ms:.0f} ms for 5% of its decisions (95th percentile) on this "
                    "machine; participants wait for it",
                )
            )
    return out


def _time_findings(definition: StudyDefinition, pre: Preflight) -> list[Finding]:
    estimate, limit = definition.timing.estimated_minutes, definition.timing.time_limit_minutes
    medians = [t.minutes_median for t in pre.times]
    low, high = min(medians), max(medians)
    span = f"{low:.1f} to {high:.1f} min" if f"{low:.1f}" != f"{high:.1f}" else f"{low:.1f} min"
    out = []
    if estimate is None:
        out.append(
            Finding(
                "time", f"the study file gives no [timing] estimated_minutes; sessions take a median {span}"
            )
        )
    elif high > estimate * (1 + TIME_TOLERANCE) or low < estimate * (1 - TIME_TOLERANCE):
        word = "longer" if high > estimate * (1 + TIME_TOLERANCE) else "shorter"
        out.append(
            Finding(
                "time",
                f"sessions take a median {span} (by simulated human) at the assumed pace, more than "
                f"{_pct(TIME_TOLERANCE)} {word} than the {estimate:g} min the study promises "
                "([timing] estimated_minutes)",
            )
        )
    slowest = max(pre.times, key=lambda t: t.minutes_p90)
    if limit is not None and slowest.minutes_p90 > limit:
        out.append(
            Finding(
                "time",
                f"with the {slowest.human} human 10% of sessions take longer than "
                f"{slowest.minutes_p90:.1f} min, past the recruiter's limit of {limit:g} min "
                "([timing] time_limit_minutes)",
            )
        )
    return out
