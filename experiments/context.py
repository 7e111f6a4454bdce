"""What an experiment gets from `twin run`: where to write, the seed, the variant, progress,
and (optionally) a Rerun recorder attached to each twin it makes."""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from experiments.spec import Overrides
from model.params import DEFAULT_PARAMS, RobotParams
from twin.recording import APP_ID, Recorder
from twin.runtime import Twin, TwinConfig


class Progress:
    """A one-line progress bar on stderr (quiet when not a terminal, apart from 10% steps)."""

    def __init__(self, label: str, total_s: float, enabled: bool = True, counting: str | None = None):
        """``total_s`` of simulated time, or with ``counting`` (say "visits") a count of those."""
        self.label, self.total, self.enabled, self.counting = label, max(total_s, 1e-9), enabled, counting
        self._last_decile = -1
        self._tty = sys.stderr.isatty()
        self._start = time.perf_counter()

    def _amount(self, value: float) -> str:
        return f"sim {value:6.1f} s" if self.counting is None else f"{value:.0f} of {self.total:.0f} {self.counting}"

    def __call__(self, sim_time_s: float) -> None:
        if not self.enabled:
            return
        fraction = max(0.0, min(1.0, sim_time_s / self.total))
        if self._tty:
            bar = "#" * int(30 * fraction)
            print(f"\r{self.label} [{bar:<30}] {100 * fraction:5.1f}% {self._amount(sim_time_s)}", end="",
                  file=sys.stderr, flush=True)
        elif int(10 * fraction) > self._last_decile:
            self._last_decile = int(10 * fraction)
            print(f"{self.label}: {100 * fraction:.0f}% ({self._amount(sim_time_s).strip()}, wall "
                  f"{time.perf_counter() - self._start:.1f} s)", file=sys.stderr, flush=True)

    def done(self) -> None:
        if self.enabled and self._tty:
            print(file=sys.stderr)


class _StreamCloser:
    """Lets a bare recording stream be closed with the twins' recorders."""

    def __init__(self, rec):
        self.rec = rec

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


@dataclass
class ExperimentContext:
    out_dir: Path
    seed: int = 0
    quick: bool = False
    rerun: bool = True
    progress: bool = True
    params: RobotParams = DEFAULT_PARAMS
    overrides: Overrides = field(default_factory=Overrides)  # the run spec's (experiments/spec.py)
    recorders: list = field(default_factory=list)
    twins: list = field(default_factory=list)  # every twin made, for where an interrupted run stopped

    def configure(self, config: TwinConfig) -> TwinConfig:
        """The experiment's configuration with the run's seed and overrides applied: the seed
        where ``config`` leaves it None (TwinConfig's default; a seed the experiment gives is
        kept), then the run's overrides of the configuration."""
        if config.seed is None:
            config = dataclasses.replace(config, seed=self.seed)
        return self.overrides.configure(config)

    def make_twin(self, config: TwinConfig, label: str = "twin") -> Twin:
        """A twin with this run's parameters, seed and configuration overrides (:meth:`configure`);
        recorded to ``recording.rrd`` (one per label) if asked."""
        twin = Twin(self.configure(config), self.params)
        self.twins.append(twin)
        if self.rerun:
            name = "recording.rrd" if not self.recorders else f"recording_{label}.rrd"
            self.recorders.append(Recorder(twin, self.out_dir / name, recording_id=f"{label}-seed{self.seed}"))
        return twin

    def recording(self, name: str | None = None):
        """A Rerun recording for an experiment that logs its own data (not a twin's), or None
        when the run is asked to write none; ``recording.rrd`` unless a twin's recording has that
        name already (then ``recording_data.rrd``)."""
        if not self.rerun:
            return None
        if name is None:
            name = "recording.rrd" if not self.recorders else "recording_data.rrd"
        import rerun as rr

        rec = rr.RecordingStream(APP_ID, recording_id=f"{self.out_dir.name}-seed{self.seed}")
        rec.save(str(self.out_dir / name))
        self.recorders.append(_StreamCloser(rec))
        return rec

    def recording_of(self, twin: Twin):
        """The Rerun stream recording ``twin`` (to add the robot's map beside it), or None."""
        return next((r.rec for r in self.recorders if getattr(r, "twin", None) is twin), None)

    def record_series(self, twin: Twin, group: str, times_s, series: dict) -> None:
        """Add an experiment's own time series (name -> values at ``times_s``, the twin's
        simulated time) to ``twin``'s recording under ``/signals/<group>/``; nothing when the run
        records none."""
        recorder = next((r for r in self.recorders if getattr(r, "twin", None) is twin), None)
        if recorder is not None:
            for name, values in series.items():
                recorder.send_series(f"{group}/{name}", times_s, values)

    def progress_bar(self, label: str, total_s: float, counting: str | None = None) -> Progress:
        return Progress(label, total_s, self.progress, counting)

    def sim_time_s(self) -> float | None:
        """The simulated time the last twin made had reached (None: no twin made)."""
        return round(self.twins[-1].time_s, 4) if self.twins else None

    def close(self) -> None:
        """Close every recorder (finalising its file); the first error is raised after all are tried."""
        failure = None
        for recorder in self.recorders:
            try:
                recorder.close()
            except (OSError, RuntimeError) as error:
                failure = failure or error
        self.recorders.clear()
        if failure is not None:
            raise failure
