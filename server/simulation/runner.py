"""Play the configurations of a run on a pool of processes.

Each configuration is one task (``study.experiments.run_configuration``); its result depends only
on the settings, its index and the configuration itself, so the results, put back in index order,
are the same whatever the number of workers. Workers are started with ``spawn`` (the same on
Linux and macOS, and safe whatever threads the parent runs).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any

from study.experiments import ConfigurationResult, Settings, run_configuration


def _play(settings: Settings, index: int, config: Any) -> ConfigurationResult:
    return run_configuration(settings, index, config)


def run_all(
    settings: Settings,
    configs: Sequence[Any],
    *,
    workers: int,
    on_done: Callable[[int], None] | None = None,
) -> tuple[ConfigurationResult, ...]:
    """Play every configuration, on ``workers`` processes (in this process when 1).

    ``on_done(n)`` is called with the number of configurations finished so far. Returns the
    results in configuration order.
    """
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    results: list[ConfigurationResult] = []
    if workers == 1 or len(configs) == 1:
        for index, config in enumerate(configs):
            results.append(_play(settings, index, config))
            if on_done is not None:
                on_done(len(results))
        return tuple(results)
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(configs)), mp_context=context) as pool:
        futures: list[Future[ConfigurationResult]] = [
            pool.submit(_play, settings, index, config) for index, config in enumerate(configs)
        ]
        try:
            for future in as_completed(futures):
                results.append(future.result())
                if on_done is not None:
                    on_done(len(results))
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return tuple(sorted(results, key=lambda result: result.index))
