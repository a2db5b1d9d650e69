"""Play the configurations of a run on a pool of processes or on a Dask cluster.

Each configuration is one task (``study.experiments.run_configuration``); its result depends only
on the settings, its index and the configuration itself, so the results, put back in index order,
are the same whatever runs them: this process, ``workers`` processes of this machine, or the
workers of a Dask distributed cluster. Local processes are started with ``spawn`` (the same on
Linux and macOS, and safe whatever threads the parent runs). Dask is an optional extra
(``pip install -e '.[cluster]'``), imported only when a cluster is asked for.
"""

from __future__ import annotations

import multiprocessing
import re
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import AbstractContextManager, contextmanager
from typing import Any

from study.experiments import ConfigurationResult, Settings, run_configuration
from study.robots.maxent import MaxEntFitStore

LOCAL = "local:"
"""``--cluster local:N`` starts a Dask ``LocalCluster`` of N single-threaded worker processes."""
CONNECT_TIMEOUT_S = 20
_ADDRESS = re.compile(r"^([a-z][a-z0-9+.-]*://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$")


class ClusterError(RuntimeError):
    """The Dask cluster cannot be reached or started (a one-line reason)."""


def check_cluster(address: str) -> None:
    """``ValueError`` for a malformed ``--cluster``, or when Dask is not installed.

    ``address`` is ``local:N`` (N at least 1) or a scheduler's address, ``HOST:PORT`` or
    ``PROTOCOL://HOST:PORT`` (``tcp://10.0.0.5:8786``).
    """
    if address.startswith(LOCAL):
        count = address[len(LOCAL) :]
        if not count.isdigit() or int(count) < 1:
            raise ValueError(f"--cluster local:N needs a number of workers N of at least 1, got {address!r}")
    elif not _ADDRESS.match(address):
        raise ValueError(
            f"--cluster must be local:N or a scheduler address such as tcp://HOST:8786, got {address!r}"
        )
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ValueError("--cluster needs Dask: pip install -e '.[cluster]'") from None


@contextmanager
def _processes(workers: int) -> Iterator[Executor]:
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield pool


@contextmanager
def _dask(address: str) -> Iterator[Executor]:
    from distributed import Client, LocalCluster

    try:
        if address.startswith(LOCAL):
            cluster = LocalCluster(
                n_workers=int(address[len(LOCAL) :]),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",  # its HTTP server on a free loopback port
            )
            client = Client(cluster)
        else:
            cluster, client = None, Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError) as error:
        raise ClusterError(f"cannot reach the Dask scheduler at {address}: {error}") from None
    try:
        # pure=False: every task runs (no hashing of the arguments to deduplicate them).
        yield client.get_executor(pure=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def executor(workers: int, cluster: str | None) -> AbstractContextManager[Executor]:
    """Where the games run: the Dask cluster ``cluster`` if given, else ``workers`` local processes."""
    return _dask(cluster) if cluster is not None else _processes(workers)


def where(workers: int, cluster: str | None) -> str:
    """The same, in words, for the line printed before the run."""
    if cluster is None:
        return f"{workers} process{'es' if workers > 1 else ''}"
    if cluster.startswith(LOCAL):
        return f"a local Dask cluster of {cluster[len(LOCAL) :]} worker processes"
    return f"the Dask cluster at {cluster}"


_stores: dict[Settings, MaxEntFitStore] = {}
"""The MaxEnt fit store of the run this process is playing configurations of (one run at a time)."""


def _play(settings: Settings, index: int, config: Any) -> ConfigurationResult:
    """Play one configuration in a worker process, with the store the run's earlier ones filled.

    A worker (a pool's process or a Dask worker) keeps the store of the last run it served only,
    so a long-lived Dask worker holds one run's fits, not every run's.
    """
    store = _stores.get(settings)
    if store is None:
        _stores.clear()
        store = _stores[settings] = MaxEntFitStore()
    return run_configuration(settings, index, config, store)


def run_all(
    settings: Settings,
    configs: Sequence[Any],
    *,
    workers: int,
    cluster: str | None = None,
    on_done: Callable[[int], None] | None = None,
) -> tuple[ConfigurationResult, ...]:
    """Play every configuration, on ``workers`` processes (in this process when 1) or on ``cluster``.

    ``cluster`` is a Dask scheduler's address or ``local:N`` (see ``check_cluster``).
    ``on_done(n)`` is called with the number of configurations finished so far. Returns the
    results in configuration order.
    """
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    results: list[ConfigurationResult] = []
    if cluster is None and (workers == 1 or len(configs) == 1):
        store = MaxEntFitStore()
        for index, config in enumerate(configs):
            results.append(run_configuration(settings, index, config, store))
            if on_done is not None:
                on_done(len(results))
        return tuple(results)
    with executor(min(workers, len(configs)), cluster) as pool:
        futures: list[Future[ConfigurationResult]] = [
            pool.submit(_play, settings, index, config) for index, config in enumerate(configs)
        ]
        try:
            for future in as_completed(futures):
                results.append(future.result())
                if on_done is not None:
                    on_done(len(results))
        except BaseException:
            for future in futures:
                future.cancel()
            raise
    return tuple(sorted(results, key=lambda result: result.index))
