"""The processes of a pre-flight: started once, for the simulated sessions and the figures.

Each simulation task is one participant with one simulated human
(``server.preflight.play.simulate``); its result depends only on the study's text, the participant
and the human, so results put back in task order are the same whatever the number of workers.
The same pool draws the figures (``server.preflight.figures``). Workers start with ``spawn``, as
``icpl simulate``'s do (``server.simulation.runner``); with one worker everything runs in this
process.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from types import TracebackType
from typing import Any, TypeVar

from server.preflight.play import ParticipantResult, simulate
from server.preflight.sessions import SimulatedHuman, SimulatedParticipant

T = TypeVar("T")


@dataclass(frozen=True)
class Task:
    """One simulated session to play; ``compare`` asks for the counterfactual partner comparison."""

    participant: SimulatedParticipant
    human: SimulatedHuman
    compare: bool


def play(source: str, task: Task) -> ParticipantResult:
    """Play one task."""
    return simulate(source, task.participant, task.human, compare=task.compare)


def play_all(source: str, tasks: Sequence[Task]) -> list[ParticipantResult]:
    """Play ``tasks`` one after another in one process (what a worker runs)."""
    return [play(source, task) for task in tasks]


def _measured(function: Callable[..., T], *args: Any) -> tuple[T, float]:
    """``function(*args)`` and the CPU seconds it took in the worker."""
    started = time.process_time()
    result = function(*args)
    return result, time.process_time() - started


class Workers:
    """``count`` worker processes for the whole pre-flight (none when ``count`` is 1); a context manager.

    ``task_cpu_seconds`` adds up the CPU time of every task finished on a worker (their start-up
    not counted): the workers live past the point where their own CPU could be read.
    """

    def __init__(self, count: int) -> None:
        if count < 1:
            raise ValueError(f"workers must be at least 1, got {count}")
        self.count = count
        self.task_cpu_seconds = 0.0
        self._pool = (
            ProcessPoolExecutor(max_workers=count, mp_context=multiprocessing.get_context("spawn"))
            if count > 1
            else None
        )

    def __enter__(self) -> Workers:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=kind is not None)

    def submit(self, function: Callable[..., T], *args: Any) -> Future[T]:
        """Run ``function(*args)`` on a worker (here and now with one worker); its future."""
        future: Future[T] = Future()
        if self._pool is None:
            try:
                future.set_result(function(*args))
            except Exception as error:  # handed to whoever asks for the result, as a pool would
                future.set_exception(error)
            return future

        def relay(measured: Future[tuple[T, float]]) -> None:
            try:
                result, seconds = measured.result()
            except BaseException as error:
                future.set_exception(error)
                return
            self.task_cpu_seconds += seconds  # callbacks run one at a time, on the pool's thread
            future.set_result(result)

        self._pool.submit(_measured, function, *args).add_done_callback(relay)
        return future

    def run_tasks(
        self,
        source: str,
        tasks: Sequence[Task],
        on_result: Callable[[int, ParticipantResult], None] | None = None,
    ) -> tuple[ParticipantResult, ...]:
        """Play every task; results in task order.

        A participant's tasks (one per simulated human) go to one worker together: they share
        the participant's games and robots (``server.services.games`` caches them per process),
        which a worker then builds once rather than each worker again. Participants go in the
        order of their first task. ``on_result(i, result)`` is called in this process for every
        task as its participant's tasks finish (task by task, in task order, with one worker).
        """
        done: dict[int, ParticipantResult] = {}

        def finished(i: int, result: ParticipantResult) -> None:
            done[i] = result
            if on_result is not None:
                on_result(i, result)

        if self._pool is None:
            for i, task in enumerate(tasks):
                finished(i, play(source, task))
        else:
            groups: dict[int, list[int]] = {}
            for i, task in enumerate(tasks):
                groups.setdefault(task.participant.index, []).append(i)
            futures = {
                self.submit(play_all, source, [tasks[i] for i in group]): group for group in groups.values()
            }
            for future in as_completed(futures):
                for i, result in zip(futures[future], future.result(), strict=True):
                    finished(i, result)
        return tuple(done[i] for i in range(len(tasks)))
