"""The compiled inner loop (twin/inner_loop.py): the chips it clocks are the chips the register
tests check, logging never changes a run, bad times are refused, and a short run's figures are
pinned so that a machine (or a numba build) that computes differently fails here."""

import math
import os

import numba
import numpy as np
import pytest

import controllers.compiled as compiled
from controllers.hctl1100 import FIELDS, HCTL1100
from controllers.host_api import MotionController
from twin.sensors.encoders import encoder_counts
from twin.runtime import Twin, TwinConfig, chip_sample_steps
from twin.scheduler import Scheduler


def _moving_twin(seed: int = 0) -> Twin:
    twin = Twin(TwinConfig(arena="rectangle", drive_case="3", start_pose=(-0.5, 0.0, 0.0), seed=seed))
    twin.hardware.sensing.start(None)
    twin.hardware.drive.trapezoidal_move(round(0.3 * twin.params.odometry.counts_per_m), 4, 5)
    twin.hardware.steering.move_to(450)  # 15 degrees of wheel while driving: both chips and both motors at work
    return twin


def test_the_loop_clocks_the_same_chip_code_the_register_tests_check():
    """Replay the encoders the loop's chips saw into fresh chips driven through the Python API:
    every register of both chips ends the same."""
    twin = _moving_twin()
    start = twin._data.qpos.copy()
    _, _, qpos = twin.experimenter.trace(1.0)
    drive, steering = HCTL1100("drive"), HCTL1100("steering")
    MotionController(drive).initialise("3")
    MotionController(steering).initialise_stepper(align=False)
    MotionController(drive).trapezoidal_move(round(0.3 * twin.params.odometry.counts_per_m), 4, 5)
    MotionController(steering).move_to(450)
    q_odometry = twin._model.joint("odometry_wheel").qposadr[0]
    q_steer = twin._model.joint("steer_motor").qposadr[0]
    before = np.vstack([start, qpos[:-1]])  # the state each step starts from
    for k in range(0, len(qpos), twin.chip_sample_steps):
        steering.sample(encoder_counts(before[k, q_steer], twin._encoders.steering_counts_per_rad))
        drive.sample(encoder_counts(before[k, q_odometry], twin._encoders.odometry_counts_per_rad))
    # every field but the latch of the actual position, which the host's reads set
    for field in FIELDS:
        if field != "latched_actual":
            assert drive.record[field] == twin.hardware.drive_chip.record[field], field
            assert steering.record[field] == twin.hardware.steer_chip.record[field], field
    assert twin.hardware.drive_chip.command != 0 and twin.hardware.steer_chip.actual_position != 0


def test_a_recording_or_a_single_step_at_a_time_changes_nothing(tmp_path):
    from twin.recording import Recorder

    plain, recorded, stepped = _moving_twin(), _moving_twin(), _moving_twin()
    plain.run_for(0.5)
    recorder = Recorder(recorded, tmp_path / "r.rrd", recording_id="test")
    recorded.run_for(0.5)
    recorder.close()
    for _ in range(round(0.5 / stepped._model.opt.timestep)):
        stepped.step()
    for other in (recorded, stepped):
        assert np.array_equal(plain._data.qpos, other._data.qpos)
        assert plain.robot.odometry == other.robot.odometry
        assert [r.ranges_m for r in plain._host.rounds] == [r.ranges_m for r in other._host.rounds]


def test_numba_generates_for_the_generic_processor():
    assert numba.config.CPU_NAME == "generic" and numba.config.CPU_FEATURES == ""


# A short run's figures at 12 significant digits, from the committed code on x86-64 with the
# pinned packages (pyproject.toml). A machine that computes differently fails here: compare
# its `twin bench` and numba target before trusting its figures.
PINNED = {
    "x_m": -0.19887369112,
    "y_m": 0.0805352115283,
    "yaw_rad": -0.00830058397758,
    "odometry_x_m": 0.301062950118,
    "odometry_y_m": 0.0806509500672,
    "first_ranges_m": [1.53607114448, 1.63351438448, 1.15933636448, 0.807305504482, 0.533503724482, 0.819657464482],
}


def _short_run_figures() -> dict:
    twin = _moving_twin(seed=7)
    twin.run_for(2.0)
    x, y = twin.experimenter.truth.xy
    ranges = [r for rnd in twin._host.rounds for r in rnd.ranges_m if r is not None][:6]
    return {"x_m": float(x), "y_m": float(y), "yaw_rad": float(twin.experimenter.truth.yaw),
            "odometry_x_m": twin.robot.odometry.x_m, "odometry_y_m": twin.robot.odometry.y_m,
            "first_ranges_m": [float(r) for r in ranges]}


def test_a_short_run_gives_the_pinned_figures_to_12_significant_digits():
    got = _short_run_figures()
    for key, want in PINNED.items():
        for g, w in zip(np.atleast_1d(got[key]), np.atleast_1d(want)):
            assert float(f"{g:.12g}") == float(f"{w:.12g}"), (key, got[key], want)


@pytest.mark.parametrize("bad", [math.nan, math.inf, "1", None])
def test_the_scheduler_refuses_times_that_are_not_finite_numbers(bad):
    s = Scheduler(0.001024)
    for schedule in (lambda: s.at(bad, print, "x"), lambda: s.after(bad, print, "x"),
                     lambda: s.every(bad, print, "x"), lambda: s.every(1.0, print, "x", phase_s=bad)):
        with pytest.raises(ValueError, match="x: the .* must be a finite number of seconds"):
            schedule()


def test_bad_head_steps_and_run_lengths_are_refused_before_anything_runs():
    twin = Twin()
    with pytest.raises(ValueError, match="rate must be a positive number"):
        twin.step_head(3, rate_steps_per_s=math.nan)
    with pytest.raises(ValueError, match="whole number of steps"):
        twin.step_head(2.5)
    for bad in (-5, math.nan, math.inf):
        with pytest.raises(ValueError, match="run_for's seconds must be a finite, non-negative number"):
            twin.run_for(bad)
        with pytest.raises(ValueError, match="run_until's timeout must be"):
            twin.run_until(lambda: False, bad)
    assert twin.time_s == 0.0


def test_the_chip_period_must_be_a_whole_number_of_physics_steps():
    assert chip_sample_steps(0.001024) == 2 and chip_sample_steps(0.002048) == 1
    with pytest.raises(ValueError, match="does not divide the chips' sample period"):
        chip_sample_steps(0.0015)


def test_the_compiled_cache_is_keyed_by_every_compiled_module(tmp_path, monkeypatch):
    """numba checks only a function's own file before loading it from its cache, so the cache's
    folder is named by a hash of every compiled module: an edit to a kernel the loop calls moves
    the loop to a fresh folder instead of leaving it on the old machine code."""
    assert os.environ["NUMBA_CACHE_DIR"].endswith(compiled.source_digest())
    for package in compiled.COMPILED_PACKAGES:
        (tmp_path / package).mkdir()
    kernel = tmp_path / "twin" / "kernel.py"
    kernel.write_text("from controllers.compiled import njit\n")
    (tmp_path / "twin" / "plain.py").write_text("x = 1\n")
    monkeypatch.setattr(compiled, "ROOT", tmp_path)
    before = compiled.source_digest()
    (tmp_path / "twin" / "plain.py").write_text("x = 2\n")
    assert compiled.source_digest() == before  # a module without compiled code does not count
    kernel.write_text("from controllers.compiled import njit\n# edited\n")
    assert compiled.source_digest() != before
