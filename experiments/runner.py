"""Runs one experiment into a folder: metrics.json, plots, recording.rrd."""

from __future__ import annotations

import json
import signal
import sys
import time
import traceback
from functools import partial
from pathlib import Path

from model.checks import whole_number
from experiments.context import ExperimentContext
from experiments.output import Interrupted, Staging, check_output_folder, write_json_atomic
from experiments.parallel import run_parallel
from experiments.registry import get_experiment
from twin.runtime import TwinNumericalError


class ExperimentFailed(RuntimeError):
    """The run stopped (the physics failed); partial outputs are in the folder."""


def check_seed(seed) -> int:
    if not whole_number(seed) or seed < 0:
        raise ValueError(f"the seed must be a whole number, at least 0, got {seed!r}")
    return seed


def run_experiment(name: str, out_dir: Path, seed: int = 0, quick: bool = False, rerun: bool = True,
                   progress: bool = True, force: bool = False) -> dict:
    """Run one experiment into ``out_dir`` as a transaction (experiments/output.py): the folder
    appears when the run ends, holding ``run.json`` (how it ended), ``metrics.json`` when it
    completed, plots and recordings. A recording that cannot be written costs that recording
    only (``run.json`` says so, the metrics are kept). ``force`` replaces a folder that holds
    another experiment's results or unknown files."""
    experiment = get_experiment(name)
    check_seed(seed)
    out_dir = Path(out_dir)
    check_output_folder(out_dir, name, force)
    staging = Staging(out_dir, name, seed, quick)
    context = ExperimentContext(staging.path, seed=seed, quick=quick, rerun=rerun, progress=progress)
    start = time.perf_counter()
    try:
        metrics = experiment.run(context)
    except TwinNumericalError as error:
        recording = _close(context)
        write_json_atomic(staging.path / "error.json", {"experiment": name, "seed": seed, "error": str(error),
                                                        "traceback": traceback.format_exc()})
        staging.finish("failed", error=str(error), sim_time_s=context.sim_time_s(), recording=recording)
        raise ExperimentFailed(f"{name}: {error} (partial outputs kept in {out_dir})") from error
    except (KeyboardInterrupt, Interrupted) as stop:
        number = stop.signal_number if isinstance(stop, Interrupted) else signal.SIGINT
        recording = _close(context)
        staging.finish("interrupted", signal=signal.Signals(number).name, sim_time_s=context.sim_time_s(),
                       recording=recording)
        raise Interrupted(number, out_dir, context.sim_time_s()) from None
    write_json_atomic(staging.path / "metrics.json", metrics)  # before the recorders close
    recording = _close(context)
    staging.finish("complete", wall_s=round(time.perf_counter() - start, 3), recording=recording)
    if recording != "complete":
        print(f"twin: warning: {name}: the recording could not be written ({recording}); the metrics are kept",
              file=sys.stderr)
    metrics.setdefault("_wall_s", time.perf_counter() - start)
    metrics.setdefault("_recording", recording)
    return metrics


def _close(context: ExperimentContext) -> str:
    """Close the recorders; 'complete', or what went wrong (a recording's loss is not the run's)."""
    try:
        context.close()
    except (OSError, RuntimeError) as error:
        return f"failed: {error}"
    return "complete"


class Results:
    """The experiments of one report, each run into ``out_dir/<name>/``; their metrics as written
    (plain JSON types). :meth:`run_all` runs many at once in separate processes; :meth:`metrics`
    runs one here if it has not been run. Either way each run is the same pure function of its
    name, seed and variant, so the report does not depend on how many ran at once."""

    def __init__(self, out_dir: Path, seed: int = 0, quick: bool = False, progress: bool = True):
        self.out_dir, self.seed, self.quick, self.progress = Path(out_dir), seed, quick, progress
        self._metrics: dict[str, dict] = {}

    def _read(self, name: str) -> dict:
        metrics = json.loads((self.out_dir / name / "metrics.json").read_text())
        self._metrics[name] = metrics
        return metrics

    def metrics(self, name: str) -> dict:
        if name not in self._metrics:
            run_experiment(name, self.out_dir / name, seed=self.seed, quick=self.quick, progress=self.progress,
                           force=True)
            self._read(name)
        return self._metrics[name]

    def run_all(self, names: list[str], jobs: int, extra: dict | None = None) -> dict:
        """Run the experiments not yet run, ``jobs`` at a time in worker processes, with the
        ``extra`` picklable tasks (key -> callable) beside them; one line on stderr as each
        finishes; the first failure stops the rest. Returns the extra tasks' results."""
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
        for key, result in run_parallel(tasks, jobs, self._announce(len(tasks), jobs)):
            if key in extra:
                out[key] = result
            else:
                self._read(key)
        return out

    def _announce(self, total: int, jobs: int):
        start = time.perf_counter()
        if self.progress:
            print(f"running {total} tasks, {jobs} at a time", file=sys.stderr, flush=True)
        finished = [0]

        def done(name: str, seconds: float) -> None:
            finished[0] += 1
            if self.progress:
                print(f"[{finished[0]}/{total}] {name}: done in {seconds:.1f} s "
                      f"(wall {time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)

        return done


def report_sections(results: Results, names, section_of) -> list[str]:
    """Each experiment's report section, from its metrics: ``section_of(name)`` gives (title,
    function of the metrics giving the section's lines)."""
    lines: list[str] = []
    for name in names:
        title, section = section_of(name)
        m = results.metrics(name)
        lines += [f"### {title}", "", f"`twin run {name}`; metrics in `{name}/metrics.json`.", ""]
        lines += section(m) + [""]
    return lines
