"""Where independent runs execute: a local process pool (spawn) or a Ray cluster, one interface.

Every parallel run of the project goes through an engine: `twin reproduce --jobs N`, `twin
calibrate`'s independent trials and `twin sweep`. A task is a picklable callable of no
arguments (a module-level function, or a ``functools.partial`` of one); its result must be
picklable too. Each run is a pure function of its spec, so the engine that ran it changes no
number (tests/test_sweep.py runs the same specs on both).

Ray is optional (``pip install .[cluster]``): ``RayEngine(address=None)`` starts a local Ray
instance with ``jobs`` CPUs; ``address="HOST:PORT"`` joins a running cluster (whose nodes must
have this package installed).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import socket
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from experiments.output import Interrupted

BACKENDS = ("local", "ray")
RAY_CONNECT_TIMEOUT_S = 5.0  # CHOSEN: a cluster that does not answer a TCP connection in 5 s is unreachable


class EngineError(RuntimeError):
    """The engine cannot run (Ray missing, a cluster unreachable); the message says what to do."""


@dataclass(frozen=True)
class Outcome:
    """One task's end: its result, or (``keep_going``) the error that stopped it."""

    key: str
    result: Any = None
    error: str | None = None
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None


def default_jobs() -> int:
    """The machine's cores (those this process may run on)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def check_jobs(jobs) -> int:
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number of at least 1, got {jobs!r}")
    return jobs


STOP_WAIT_S = 30.0  # CHOSEN: how long a stopped pool waits for its workers to mark their runs' folders
_IN_TASK = False  # in a pool worker: whether a task is running (SIGTERM then stops it cleanly)


_STOP_AFTER_TASK: int | None = None  # a stop Python dropped (its signal): the worker ends after its run


def _deaf(number: int, frame) -> None:
    """A run that is stopping hears no further SIGTERM (the pool may send more than one)."""


def _stop_worker(number: int, frame) -> None:
    """SIGTERM in a pool worker: a run in progress stops cleanly (it marks its folder, deaf to
    the pool's further SIGTERMs while it does); an idle worker ends at once, so it takes no
    queued task."""
    if _IN_TASK:
        signal.signal(signal.SIGTERM, _deaf)  # not SIG_IGN: a SIGTERM already pending would raise OSError
        raise Interrupted(number)
    os._exit(128 + number)


def _dropped_stop(unraisable) -> None:
    """A stop raised where an exception cannot propagate (a weak reference's callback or a
    finaliser, which the garbage collector runs at any moment; matplotlib's figures make many):
    Python drops it, so the run goes on to complete; the worker then ends without a word instead
    of taking another task. Anything else is reported as Python would."""
    global _STOP_AFTER_TASK
    if isinstance(unraisable.exc_value, Interrupted):
        _STOP_AFTER_TASK = unraisable.exc_value.signal_number
        return
    sys.__unraisablehook__(unraisable)


def _worker_started() -> None:
    """In each pool worker: SIGTERM stops its run cleanly and ends the worker; SIGINT, which a
    terminal sends to the whole group, is left to the parent, which stops the workers itself."""
    signal.signal(signal.SIGTERM, _stop_worker)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.unraisablehook = _dropped_stop


def _in_worker(task: Callable[[], Any], keep_going: bool) -> tuple[Any, str | None, float]:
    """:func:`timed` in a pool worker. A worker whose run was interrupted ends once the run has
    marked its folder: it starts none of the tasks already queued for it."""
    global _IN_TASK
    _IN_TASK = True
    try:
        return timed(task, keep_going)
    except Interrupted as stop:
        sys.stderr.flush()
        os._exit(128 + stop.signal_number)
    finally:
        _IN_TASK = False
        if _STOP_AFTER_TASK is not None:  # its run completed (and is marked so); no further task
            sys.stderr.flush()
            os._exit(128 + _STOP_AFTER_TASK)


def timed(task: Callable[[], Any], keep_going: bool) -> tuple[Any, str | None, float]:
    """Run ``task``; (result, None, seconds), or with ``keep_going`` (None, the error, seconds)."""
    start = time.perf_counter()
    try:
        return task(), None, time.perf_counter() - start
    except Exception as error:  # noqa: BLE001 - a sweep records any failure of a run and goes on
        if not keep_going:
            raise
        last = traceback.extract_tb(error.__traceback__)[-1]
        where = f" ({os.path.basename(last.filename)}:{last.lineno})" if last else ""
        return None, f"{type(error).__name__}: {error}{where}", time.perf_counter() - start


def _finished(key: str, returned: tuple[Any, str | None, float],
              on_done: Callable[[Outcome], None] | None) -> Outcome:
    """What :func:`timed` returned for ``key`` as an Outcome, reported to ``on_done``."""
    outcome = Outcome(key, *returned)
    if on_done is not None:
        on_done(outcome)
    return outcome


class LocalEngine:
    """A process pool started with ``spawn`` (each worker a fresh interpreter); tasks handed out
    in the order given, outcomes yielded as they finish."""

    name = "local"

    def __init__(self, jobs: int | None = None):
        self.jobs = check_jobs(default_jobs() if jobs is None else jobs)

    def run(self, tasks: Mapping[str, Callable[[], Any]], on_done: Callable[[Outcome], None] | None = None,
            keep_going: bool = False) -> Iterator[Outcome]:
        """Yield each task's :class:`Outcome` as it finishes (after ``on_done``). Without
        ``keep_going`` a task that raises, and with it an interruption here (Ctrl-C, SIGTERM),
        cancels those not yet started, stops the running ones (SIGTERM: each marks its folder,
        then its worker ends, starting nothing more) and re-raises."""
        if not tasks:
            return
        order = {key: k for k, key in enumerate(tasks)}
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=max(1, min(self.jobs, len(tasks))), mp_context=context,
                                 initializer=_worker_started) as pool:
            pending: dict[Future, str] = {pool.submit(_in_worker, task, keep_going): key
                                          for key, task in tasks.items()}
            try:
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for future in sorted(finished, key=lambda f: order[pending[f]]):
                        yield _finished(pending.pop(future), future.result(), on_done)
            except BaseException:
                workers = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
                pool.shutdown(wait=False, cancel_futures=True)  # nothing more is handed out
                for process in workers:
                    if process.is_alive():
                        process.terminate()  # each running task marks its folder; each worker then ends
                for process in workers:  # the command ends once its runs are marked, not before
                    process.join(STOP_WAIT_S)
                raise

    def close(self) -> None:
        """Nothing to release: each :meth:`run` owns its pool."""


def _reachable(address: str) -> None:
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise EngineError(f"a Ray address is HOST:PORT (the head node's GCS port, as 10.0.0.5:6379), got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as error:
        raise EngineError(f"cannot reach the Ray cluster at {address}: {error.strerror or error}") from None


class RayEngine:
    """Tasks as Ray remote functions, at most ``jobs`` in flight; a local Ray instance with ``jobs``
    CPUs when no ``address`` is given."""

    name = "ray"

    def __init__(self, jobs: int | None = None, address: str | None = None):
        self.jobs = check_jobs(default_jobs() if jobs is None else jobs)
        try:
            import ray
        except ImportError:
            raise EngineError("the ray backend needs Ray: pip install '.[cluster]' (or pip install ray)") from None
        if address is not None:
            _reachable(address)
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            options = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
            try:
                if address is None:
                    ray.init(num_cpus=self.jobs, **options)
                else:
                    ray.init(address=address, **options)
            except (ConnectionError, RuntimeError, ValueError) as error:
                raise EngineError(f"Ray could not start{'' if address is None else ' at ' + address}: {error}") from None
        self._remote = ray.remote(num_cpus=1, max_retries=0)(timed)

    def run(self, tasks: Mapping[str, Callable[[], Any]], on_done: Callable[[Outcome], None] | None = None,
            keep_going: bool = False) -> Iterator[Outcome]:
        ray = self._ray
        waiting = list(tasks.items())
        order = {key: k for k, key in enumerate(tasks)}
        in_flight: dict[Any, str] = {}
        try:
            while waiting or in_flight:
                while waiting and len(in_flight) < self.jobs:
                    key, task = waiting.pop(0)
                    in_flight[self._remote.remote(task, keep_going)] = key
                done, _ = ray.wait(list(in_flight), num_returns=1)
                for ref in sorted(done, key=lambda r: order[in_flight[r]]):
                    yield _finished(in_flight.pop(ref), ray.get(ref), on_done)
        except BaseException:
            for ref in in_flight:
                ray.cancel(ref, force=True)
            raise

    def close(self) -> None:
        """Shut down the Ray instance this engine started (a cluster joined is left running)."""
        if self._started and self._ray.is_initialized():
            self._ray.shutdown()


def make_engine(backend: str = "local", jobs: int | None = None, address: str | None = None):
    """The engine a user asked for by name; ``address`` only with Ray."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; known backends: {', '.join(BACKENDS)}")
    if backend == "local":
        if address is not None:
            raise ValueError("--address names a Ray cluster: it goes with --backend ray")
        return LocalEngine(jobs)
    return RayEngine(jobs, address)
