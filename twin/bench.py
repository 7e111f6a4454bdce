"""`twin bench`: the full twin against bare `mj_step` on the same model, torques and simulated time.

Each round runs the same scene three ways and times them in the same process, one after another:

* the twin: chips, motor models, encoders, bumpers, host, EERUF sonar at its 200 ms default
  period, while the drive chip runs a trapezoidal move and the steering chip holds its wheels,
  no logging;
* the same run with its Rerun recording (to a temporary ``.rrd``): the run and the recording's
  close timed, not the one-off logging of the static scene when the recorder is made;
* bare MuJoCo: the same model stepped with the twin's own motor torques, replayed step for step
  from a compiled loop (the cheapest way ``mj_step`` can be called), and from a Python loop.

The figures are medians over the rounds; ratios are taken within a round, since machines are
noisy and differ. A round is 10 simulated seconds by default: the recording's one-off costs at
its close (the last columns sent, the file flushed: about 25 ms here) would otherwise weigh more
than in any experiment, the shortest of which runs for tens of seconds. ``overhead_ratio`` = twin / bare compiled replay; ``recording_ratio`` =
recorded / unrecorded twin; ``real_time_factor`` = simulated over wall-clock time of the twin.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import mujoco

from model.checks import finite_number, whole_number
from model.params import DEFAULT_PARAMS, RobotParams
from controllers.compiled import njit
from twin.mujoco_c import mj_step
from twin.recording import Recorder
from twin.runtime import Twin, TwinConfig

MAX_SECONDS = 600.0  # a benchmark of more simulated time than this is a mistake
MAX_ROUNDS = 100


@njit(cache=True)
def _replay(model_address, data_address, ctrl, torques) -> None:
    for i in range(torques.shape[0]):
        ctrl[:] = torques[i]
        mj_step(model_address, data_address)


def _scenario(sonar: bool = True, params: RobotParams = DEFAULT_PARAMS) -> Twin:
    twin = Twin(TwinConfig(arena="rectangle", drive_case="3", start_pose=(-0.5, 0.0, 0.0)), params)
    if sonar:
        twin.hardware.sensing.start(None)
    twin._drive.trapezoidal_move(round(0.8 * twin.params.odometry.counts_per_m), 4, 5)
    return twin


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def check_arguments(seconds: float, rounds: int) -> None:
    """A clear error for a benchmark that cannot be run (names the option)."""
    if not finite_number(seconds) or not 0 < seconds <= MAX_SECONDS:
        raise ValueError(f"--seconds must be a number of simulated seconds in (0, {MAX_SECONDS:g}], got {seconds!r}")
    if not whole_number(rounds) or not 1 <= rounds <= MAX_ROUNDS:
        raise ValueError(f"--rounds must be a whole number from 1 to {MAX_ROUNDS}, got {rounds!r}")


def bench_round(seconds: float, recording_dir: Path, index: int, params: RobotParams = DEFAULT_PARAMS) -> dict:
    """One round (module docstring): the twin with and without the sonar, recorded, and bare
    ``mj_step`` replaying its torques, each over ``seconds``; per-step costs and the ratios."""
    twin = _scenario(params=params)
    twin_wall = _timed(lambda: twin.run_for(seconds))
    fired = twin._eeruf.fired

    quiet = _scenario(sonar=False, params=params)
    quiet_wall = _timed(lambda: quiet.run_for(seconds))

    recorded = _scenario(params=params)
    recorder = Recorder(recorded, recording_dir / f"bench-{index}.rrd", recording_id=f"bench-{index}")
    recorded_wall = _timed(lambda: (recorded.run_for(seconds), recorder.close()))

    traced = _scenario(params=params)
    _, torques, _ = traced.experimenter.trace(seconds)
    model = traced._model
    data = traced._scene.make_data()
    steps = len(torques)
    bare_wall = _timed(lambda: _replay(model._address, data._address, data.ctrl, torques))
    data = traced._scene.make_data()

    def python_loop() -> None:
        for row in torques:
            data.ctrl[:] = row
            mujoco.mj_step(model, data)

    python_wall = _timed(python_loop)
    return {
        "steps": steps,
        "sonar_firings": fired,
        "mj_step_us": bare_wall / steps * 1e6,
        "mj_step_python_loop_us": python_wall / steps * 1e6,
        "twin_step_us": twin_wall / steps * 1e6,
        "twin_step_no_sonar_us": quiet_wall / steps * 1e6,
        "recorded_step_us": recorded_wall / steps * 1e6,
        "overhead_ratio": twin_wall / bare_wall,
        "overhead_ratio_no_sonar": quiet_wall / bare_wall,
        "recording_ratio": recorded_wall / twin_wall,
        "real_time_factor": seconds / twin_wall,
        "bare_real_time_factor": seconds / bare_wall,
    }


DEFAULT_SECONDS = 10.0
WARM_SECONDS = 0.7  # the warm-up round: EERUF's first round (fired 0.2-0.4 s at 200 ms) closes at about 0.46 s


def benchmark(seconds: float = DEFAULT_SECONDS, rounds: int = 3, params: RobotParams = DEFAULT_PARAMS) -> dict:
    """Medians over ``rounds`` rounds of ``seconds`` simulated seconds each (module docstring),
    of the twin with ``params`` (the model's by default; benchmarks compare variants with it)."""
    check_arguments(seconds, rounds)
    with tempfile.TemporaryDirectory(prefix="twin-bench-") as folder:
        # compile (or load) the compiled code, warm the caches: long enough for a sensing round to
        # close, so that every kernel Python calls then is loaded before the rounds are timed
        bench_round(WARM_SECONDS, Path(folder), -1, params)
        results = [bench_round(seconds, Path(folder), k, params) for k in range(rounds)]
    twin = _scenario(sonar=False, params=params)
    summary: dict = {"simulated_s": seconds, "rounds": rounds, "timestep_s": twin._model.opt.timestep}
    for key in results[0]:
        values = [r[key] for r in results]
        summary[key] = statistics.median(values) if isinstance(values[0], float) else values[0]
    summary["per_round"] = {key: [r[key] for r in results] for key in ("overhead_ratio", "real_time_factor",
                                                                       "recording_ratio")}
    return summary


def as_rows(summary: dict) -> list[tuple[str, str]]:
    """The summary as (name, value) rows for a terminal."""
    rows = []
    for key, value in summary.items():
        if isinstance(value, dict):
            for name, values in value.items():
                rows.append((f"{name} per round", ", ".join(f"{v:.3f}" for v in values)))
        elif isinstance(value, float):
            rows.append((key, f"{value:.4g}" if key == "timestep_s" else f"{value:.3f}"))
        else:
            rows.append((key, str(value)))
    return rows
