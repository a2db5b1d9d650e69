"""Read a ``--config-file`` (a JSON list of configurations) or a ``--study`` file instead of random draws."""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass

import numpy as np

from server.definition.loader import load_study
from server.services.assignment import individual_rewards
from study.domains.decluttering import PAPER_TYPES, DeclutterConfig, distinct_permutations
from study.experiments import Domain, configuration_from_mapping


def read_config_file(path: pathlib.Path, domain: Domain) -> tuple[DeclutterConfig, ...]:
    """The configurations in ``path``; ``ValueError`` naming the file (and entry) on a bad one.

    Each entry is an object as ``study.experiments.configuration_from_mapping`` describes.
    """
    try:
        data = json.loads(path.read_text())
    except OSError as error:
        raise ValueError(f"cannot read the config file {path}: {error.strerror or error}") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"the config file {path} is not valid JSON: {error}") from None
    if not isinstance(data, list) or not data:
        raise ValueError(f"the config file {path} must hold a non-empty JSON list of configurations")
    configs = []
    for number, entry in enumerate(data, start=1):
        try:
            configs.append(configuration_from_mapping(entry, domain))
        except ValueError as error:
            raise ValueError(f"{path}, configuration {number}: {error}") from None
    return tuple(configs)


@dataclass(frozen=True)
class StudyTask:
    """What a study file fixes for a simulation: its preset, rounds per partner and participants' rewards."""

    preset: str
    rounds: int
    configurations: tuple[DeclutterConfig, ...]


def participant_seed(seed: int, index: int) -> int:
    """The seed of simulated participant ``index``: 62 bits, as the server draws a real one's."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1, dtype=np.uint64)[0] >> 2)


def read_study(path: pathlib.Path, count: int, seed: int) -> StudyTask:
    """The task of the study file at ``path`` and ``count`` simulated participants' configurations.

    Each participant's values come from ``server.services.assignment.individual_rewards``, the
    function that draws a real participant's, with the seed ``participant_seed(seed, i)``; the
    layout is the study's and ``Θ^h`` the distinct permutations of the values, as in the server's
    games. The study's object types must be the paper's (heavy fragile, heavy non-fragile, light
    fragile, in that order), the types ``icpl simulate`` builds; ``ValueError`` otherwise.
    """
    if count < 1:
        raise ValueError(f"--configs must be at least 1 simulated participant, got {count}")
    try:
        definition = load_study(path).definition
    except ValueError as error:
        raise ValueError(" ".join(str(error).split())) from None
    kinds = tuple((t.heavy, t.fragile) for t in definition.task.object_types)
    if kinds != tuple((t.heavy, t.fragile) for t in PAPER_TYPES):
        raise ValueError(
            f"study file {path}: icpl simulate runs the paper's object types (heavy fragile, heavy "
            "non-fragile, light fragile, in that order)"
        )
    layout = tuple(int(c) for c in definition.task.layout)
    configurations = []
    for i in range(count):
        human, robot = individual_rewards(definition, participant_seed(seed, i))
        configurations.append(DeclutterConfig(human, robot, layout, distinct_permutations(human)))
    return StudyTask(definition.task.preset, definition.task.rounds_per_partner, tuple(configurations))
