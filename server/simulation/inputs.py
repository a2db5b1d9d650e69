"""Read a ``--config-file``: a JSON list of configurations to run instead of random ones."""

from __future__ import annotations

import json
import pathlib

from study.domains.decluttering import DeclutterConfig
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
