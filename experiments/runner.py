"""Runs one experiment into a folder (metrics.json, plots, recording.rrd with its trajectories.csv), and many at
once for a report."""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
import traceback
from functools import partial
from pathlib import Path

from model.checks import whole_number
from experiments.context import ExperimentContext
from experiments.output import Interrupted, Staging, check_output_folder, now_utc, write_json_atomic
from experiments.provenance import provenance
from experiments.spec import Overrides, RunSpec, check_overrides, params_hash
from experiments.engine import LocalEngine, Outcome
from experiments.registry import get_experiment, result_from_json, result_to_json
from twin.runtime import TwinNumericalError


class ExperimentFailed(RuntimeError):
    """The run stopped (the physics failed); partial outputs are in the folder."""


def check_seed(seed) -> int:
    if not whole_number(seed) or seed < 0:
        raise ValueError(f"the seed must be a whole number, at least 0, got {seed!r}")
    return seed


CLOCK_FIELDS = ("started_utc", "ended_utc", "wall_s")  # the run block's clocks: left out when runs are compared


def run_block(spec: RunSpec, overrides: Overrides, started_utc: str, wall_s: float) -> dict:
    """The provenance of one run, as metrics.json's ``run`` block: the spec, a hash of the full
    parameter set, the code and library versions, the machine, and (CLOCK_FIELDS) when and how long."""
    return {"spec": spec.as_json(), "experiment": spec.experiment, "seed": spec.seed, "quick": spec.quick,
            "overrides": dict(overrides.given), "params_sha256": params_hash(overrides.params, overrides.config),
            **provenance(), "started_utc": started_utc, "ended_utc": now_utc(), "wall_s": round(wall_s, 3)}


def comparable_metrics(folder: Path) -> dict:
    """A run's ``metrics.json`` without the run block's clocks: what two runs of one spec share,
    bit for bit, whatever machine, engine or moment ran them."""
    metrics = json.loads((Path(folder) / "metrics.json").read_text())
    for name in CLOCK_FIELDS:
        metrics.get("run", {}).pop(name, None)
    return metrics


def run_experiment(name: str, out_dir: Path, seed: int = 0, quick: bool = False, rerun: bool = True,
                   progress: bool = True, force: bool = False, overrides=()):
    """Run one experiment into ``out_dir`` as a transaction (experiments/output.py): the folder
    appears when the run ends, holding ``run.json`` (how it ended, the files written),
    ``metrics.json`` when it completed, plots and recordings. A recording that cannot be written
    costs that recording only (``run.json`` says so, the metrics are kept). ``force`` replaces a
    folder that holds another experiment's run (never files no run wrote, nor the working
    directory). A run that does not complete leaves a complete run in ``out_dir`` in place (its
    own outputs go beside it). ``overrides`` (``PATH=VALUE`` texts or (path, value) pairs,
    experiments/spec.py) are checked before anything is written. Returns the experiment's typed
    result; ``metrics.json`` holds it with its ``run`` block."""
    experiment = get_experiment(name)
    check_seed(seed)
    checked = check_overrides(experiment, overrides)
    out_dir = Path(out_dir)
    check_output_folder(out_dir, name, force)
    held = HeldStops()  # a stop now waits for the try below
    try:
        staging = Staging(out_dir, name, seed, quick, force)
        context = ExperimentContext(staging.path, seed=seed, quick=quick, rerun=rerun, progress=progress,
                                    params=checked.params, overrides=checked)
    except BaseException:
        held.release()
        raise
    spec = RunSpec(name, seed, quick, checked.given)
    started_utc, start = now_utc(), time.perf_counter()
    try:
        held.release()  # a stop held back till now stops the run here, marked
        result = experiment.run(context)
    except TwinNumericalError as error:
        recording = _close(context)
        write_json_atomic(staging.path / "error.json", {"experiment": name, "seed": seed, "error": str(error),
                                                        "traceback": traceback.format_exc()})
        kept = staging.finish("failed", error=str(error), sim_time_s=context.sim_time_s(), recording=recording)
        raise ExperimentFailed(f"{name}: {error} (partial outputs kept in {kept})") from error
    except (KeyboardInterrupt, Interrupted) as stop:
        number = stop.signal_number if isinstance(stop, Interrupted) else signal.SIGINT
        recording = _close(context)
        kept = staging.finish("interrupted", signal=signal.Signals(number).name, sim_time_s=context.sim_time_s(),
                              recording=recording)
        raise Interrupted(number, kept, context.sim_time_s()) from None
    except Exception as error:  # the experiment's own failure: marked, partial outputs kept
        recording = _close(context)
        write_json_atomic(staging.path / "error.json", {"experiment": name, "seed": seed, "error": str(error),
                                                        "traceback": traceback.format_exc()})
        kept = staging.finish("failed", error=f"{type(error).__name__}: {error}", sim_time_s=context.sim_time_s(),
                              recording=recording)
        raise ExperimentFailed(f"{name}: {type(error).__name__}: {error} (partial outputs kept in {kept})") \
            from error
    held = HeldStops()  # a finished run is kept: a stop waits
    try:
        metrics = {**result_to_json(result), "run": run_block(spec, checked, started_utc, time.perf_counter() - start)}
        write_json_atomic(staging.path / "metrics.json", metrics)  # before the recorders close
        recording = _close(context)
        staging.finish("complete", wall_s=round(time.perf_counter() - start, 3), recording=recording)
    finally:
        held.release()
    if recording != "complete":
        print(f"twin: warning: {name}: the recording could not be written ({recording}); the metrics are kept",
              file=sys.stderr)
    return result


# Ctrl-C and the pool's SIGTERM: held back while a run's folder is made and while a finished run
# is written, so that a stop lands where the run can mark its folder interrupted, or after it is complete
STOPPING_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class HeldStops:
    """Ctrl-C and SIGTERM held back from now until :meth:`release`, which lets the first one that
    came meanwhile act as it would have. Blocking them at the kernel is not enough: a signal that
    arrived a moment before has its Python handler still due, and Python runs it at its next
    chance, inside the window (a `git` subprocess's fork was one: the run's folder was left
    marked "running"); so for the window each is only noted. Outside the main thread, where
    Python runs no handler, the kernel's block is all there is."""

    def __init__(self):
        self._noted: list[int] = []
        main = threading.current_thread() is threading.main_thread()
        self._handlers = {number: signal.signal(number, self._note) for number in STOPPING_SIGNALS} if main else {}
        self._mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOPPING_SIGNALS)

    def _note(self, number: int, frame) -> None:
        self._noted.append(number)

    def release(self) -> None:
        """End the hold: the kernel's mask and the handlers as they were, then the first stop noted
        handed to its own handler (which raises, as it would have when it came)."""
        signal.pthread_sigmask(signal.SIG_SETMASK, self._mask)
        for number, handler in self._handlers.items():
            if handler is not None:  # None: a handler Python did not install, which it cannot restore
                signal.signal(number, handler)
        if self._noted:
            number = self._noted[0]
            handler = self._handlers[number]
            if callable(handler):
                handler(number, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(number)


def _close(context: ExperimentContext) -> str:
    """Close the recorders; 'complete', or what went wrong (a recording's loss is not the run's)."""
    try:
        context.close()
    except (OSError, RuntimeError) as error:
        return f"failed: {error}"
    return "complete"


def read_result(name: str, folder: Path):
    """An experiment's typed result from the ``metrics.json`` in ``folder`` (its run block aside)."""
    metrics = json.loads((Path(folder) / "metrics.json").read_text())
    metrics.pop("run", None)
    return result_from_json(get_experiment(name).result_type, metrics, f"{name}/metrics.json")


class Results:
    """The experiments of one report, each run into ``out_dir/<name>/``; their typed results as
    read back from ``metrics.json``. :meth:`run_all` runs many at once in separate processes;
    :meth:`metrics` runs one here if it has not been run. Either way each run is the same pure
    function of its name, seed and options, so the report does not depend on how many ran at once."""

    def __init__(self, out_dir: Path, seed: int = 0, quick: bool = False, progress: bool = True):
        self.out_dir, self.seed, self.quick, self.progress = Path(out_dir), seed, quick, progress
        self._metrics: dict[str, object] = {}

    def _read(self, name: str):
        self._metrics[name] = read_result(name, self.out_dir / name)
        return self._metrics[name]

    def metrics(self, name: str):
        if name not in self._metrics:
            run_experiment(name, self.out_dir / name, seed=self.seed, quick=self.quick, progress=self.progress,
                           force=True)
            self._read(name)
        return self._metrics[name]

    def run_all(self, names: list[str], jobs: int, extra: dict | None = None, engine=None) -> dict:
        """Run the experiments not yet run, ``jobs`` at a time on ``engine`` (default: the local
        process pool, experiments/engine.py), with the ``extra`` picklable tasks (key -> callable)
        beside them; one line on stderr as each finishes; the first failure stops the rest.
        Returns the extra tasks' results."""
        todo = [name for name in dict.fromkeys(names) if name not in self._metrics]
        extra = extra or {}
        if jobs <= 1:
            for name in todo:
                self.metrics(name)
            return {key: task() for key, task in extra.items()}
        tasks = {name: partial(run_experiment, name, self.out_dir / name, seed=self.seed, quick=self.quick,
                               progress=False, force=True) for name in todo}
        tasks.update(extra)
        out = {}
        engine = engine or LocalEngine(jobs)
        for outcome in engine.run(tasks, self._announce(len(tasks), engine.jobs)):
            if outcome.key in extra:
                out[outcome.key] = outcome.result
            else:
                self._read(outcome.key)
        return out

    def _announce(self, total: int, jobs: int):
        start = time.perf_counter()
        if self.progress:
            print(f"running {total} tasks, {jobs} at a time", file=sys.stderr, flush=True)
        finished = [0]

        def done(outcome: Outcome) -> None:
            finished[0] += 1
            if self.progress:
                print(f"[{finished[0]}/{total}] {outcome.key}: done in {outcome.seconds:.1f} s "
                      f"(wall {time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)

        return done
