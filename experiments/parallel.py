"""Independent runs in parallel processes: a process pool started with ``spawn`` (each worker a
fresh interpreter, so no state leaks from the parent or between platforms' defaults), tasks
handed out in the order given, results yielded as they finish."""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from experiments.output import raise_interrupted


def default_jobs() -> int:
    """The machine's cores (those this process may run on)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _worker_started() -> None:
    """In each worker: SIGTERM stops its run cleanly (the run marks its folder); SIGINT, which a
    terminal sends to the whole group, is left to the parent, which stops the workers itself."""
    signal.signal(signal.SIGTERM, raise_interrupted)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _timed(task: Callable[[], Any]) -> tuple[Any, float]:
    start = time.perf_counter()
    result = task()
    return result, time.perf_counter() - start


def run_parallel(tasks: Mapping[str, Callable[[], Any]], jobs: int,
                 on_done: Callable[[str, float], None] | None = None) -> Iterator[tuple[str, Any]]:
    """Run each picklable ``task()`` in one of ``jobs`` worker processes; yield (key, result) as
    each finishes, after ``on_done(key, seconds)``. A task that raises, or an interruption here,
    cancels those not yet started, stops the running ones (SIGTERM: each marks its folder) and
    re-raises."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, min(jobs, len(tasks))), mp_context=context,
                             initializer=_worker_started) as pool:
        pending: dict[Future, str] = {pool.submit(_timed, task): key for key, task in tasks.items()}
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in sorted(finished, key=lambda f: list(tasks).index(pending[f])):
                    key = pending.pop(future)
                    result, seconds = future.result()
                    if on_done is not None:
                        on_done(key, seconds)
                    yield key, result
        except BaseException:
            for future in pending:
                future.cancel()
            for child in multiprocessing.active_children():  # each marks its run's folder and stops
                child.terminate()
            raise
