"""The Python API in SI units (twin/api.py): commands reach the chips in their registers'
steps, the robot's sensors and the truth are read apart, reset starts again."""

from __future__ import annotations

import math

import numpy as np
import pytest

from model.params import DEFAULT_PARAMS
from twin.api import STEER_SETTLED_COUNTS, SynchroDrive


def test_drive_and_steer_in_metres_and_radians():
    robot = SynchroDrive(arena="open", seed=0, sonar_period_s=None)
    start = robot.truth().xy_m
    speed, acceleration = robot.drive(0.5, speed_m_s=0.2, acceleration_m_s2=0.35)
    t = robot.truth()
    assert math.hypot(t.xy_m[0] - start[0], t.xy_m[1] - start[1]) == pytest.approx(0.5, abs=0.01)
    assert robot.sensors().odometry_m[0] == pytest.approx(0.5, abs=0.005)
    # the chip's steps: whole counts a sample for the speed, 1/256 count a sample squared for the
    # acceleration (its register's least significant bit, 0.0881 m/s^2 on the drive)
    e, T = DEFAULT_PARAMS.odometry.counts_per_m, DEFAULT_PARAMS.controller.chip_period_s
    assert speed == pytest.approx(round(0.2 * e * T) / (e * T)) and abs(speed - 0.2) < 0.025
    step = 1 / (256 * e * T * T)
    assert step == pytest.approx(0.0881, abs=5e-5)
    assert robot.twin.hardware.drive_chip.accel_reg == round(0.35 / step) == 4  # what the chip was given
    assert acceleration == pytest.approx(4 * step) and abs(acceleration - 0.35) <= step / 2  # within half a step
    given = robot.steer(math.pi / 2)
    # the encoder within steer's own "settled" band: the stepper yields a little against the tyres'
    # patches, which hold the twist the turn left in them
    settled_rad = math.radians(STEER_SETTLED_COUNTS / DEFAULT_PARAMS.steering.counts_per_wheel_degree)  # steer's own "settled"
    assert given == pytest.approx(math.pi / 2) and abs(robot.sensors().wheel_angle_rad - math.pi / 2) <= settled_rad + 1e-9
    robot.drive(0.3)
    t2 = robot.truth()
    assert t2.xy_m[1] - t.xy_m[1] == pytest.approx(0.3, abs=0.01) and abs(t2.xy_m[0] - t.xy_m[0]) < 0.01
    assert abs(math.degrees(t2.yaw_rad)) < 1.5  # synchro-drive: the chassis kept its heading (curvature ~1 deg/m)


def test_speed_head_magnetometer_and_sonar():
    robot = SynchroDrive(arena="rectangle", seed=1)
    given = robot.set_speed(0.1)
    e, T = DEFAULT_PARAMS.odometry.counts_per_m, DEFAULT_PARAMS.controller.chip_period_s
    assert given == pytest.approx(2 / (e * T))  # whole counts a sample: 2 is the nearest to 0.1 m/s
    robot.run(0.5)  # up to speed: the gearbox's breakaway and the chip's acceleration first
    start = robot.sensors().odometry_m[0]
    robot.run(1.5)
    assert (robot.sensors().odometry_m[0] - start) / 1.5 == pytest.approx(given, rel=0.05)
    robot.stop()
    robot.run(0.5)
    assert robot.truth().speed_m_s < 0.01
    assert robot.turn_head(math.radians(45)) == pytest.approx(math.radians(45))
    assert robot.sensors().head_angle_rad == pytest.approx(math.radians(45))
    assert 0.4 < math.hypot(*robot.read_magnetometer()) < 0.6  # the Earth's 0.5 Oe, by the robot's calibration
    s = robot.sensors()
    assert s.ranges_m.shape == (8,) and s.valid.dtype == bool and s.round_time_s is not None
    assert np.nanmax(s.ranges_m) < 3.0  # the rectangle's walls


def test_reset_starts_again_and_the_same_seed_repeats():
    robot = SynchroDrive(arena="rectangle", seed=2)
    robot.drive(0.2)
    first = robot.sensors().ranges_m
    robot.reset()
    assert robot.time_s == 0.0 and robot.sensors().odometry_m == (0.0, 0.0)
    robot.drive(0.2)
    assert np.array_equal(robot.sensors().ranges_m, first, equal_nan=True)


@pytest.mark.parametrize("call, message", [
    (lambda r: r.drive(float("nan")), "distance_m must be a finite number"),
    (lambda r: r.drive(0.1, speed_m_s=0.0), "speed_m_s must be a positive"),
    (lambda r: r.steer("left"), "wheel_angle_rad must be a finite number"),
    (lambda r: r.run(-1.0), "non-negative|must be"),
])
def test_bad_commands_are_clear_errors(call, message):
    robot = SynchroDrive(seed=0, sonar_period_s=None)
    with pytest.raises(ValueError, match=message):
        call(robot)


def test_reset_with_a_recording_starts_a_new_file_and_keeps_the_first(tmp_path):
    """Issue 30: reset() overwrote the recording made before it."""
    path = tmp_path / "run.rrd"
    robot = SynchroDrive(seed=0, sonar_period_s=None, record=path)
    robot.drive(0.1)
    robot.reset()
    first = path.stat().st_size
    robot.drive(0.2)
    robot.reset(seed=1)
    robot.close()
    assert path.stat().st_size == first > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == [  # each recording with its trajectory table
        "run.reset-1.rrd", "run.reset-1_trajectories.csv", "run.reset-2.rrd", "run.reset-2_trajectories.csv",
        "run.rrd", "run_trajectories.csv"]
    assert (tmp_path / "run.reset-1.rrd").stat().st_size > 10_000


def _rss_mb() -> float:
    import os

    return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def test_recorded_resets_do_not_grow_the_memory(tmp_path):
    """Each recorded reset kept about 3-4.5 MB (a new Rerun stream and blueprint each time,
    which rerun 0.41 never frees); one stream now: about 1 MB a reset, the allocator's, which
    fades as it does without a recording."""
    import gc

    robot = SynchroDrive(arena="rectangle", seed=0, record=tmp_path / "run.rrd")
    for _ in range(3):
        robot.reset()
        robot.run(0.05)
    gc.collect()
    before = _rss_mb()
    for _ in range(12):
        robot.reset()
        robot.run(0.05)
    gc.collect()
    robot.close()
    assert (_rss_mb() - before) / 12 < 2.5


def test_a_closed_drive_refuses_to_run_and_reset_starts_it_again():
    robot = SynchroDrive(seed=0, sonar_period_s=None)
    robot.close()
    for call in (lambda: robot.run(0.1), lambda: robot.drive(0.1), lambda: robot.sensors(), lambda: robot.time_s):
        with pytest.raises(RuntimeError, match="this SynchroDrive is closed"):
            call()
    robot.reset()
    robot.run(0.01)
    assert robot.time_s > 0
    with SynchroDrive(seed=0, sonar_period_s=None) as inside:
        inside.run(0.01)
    with pytest.raises(RuntimeError, match="closed"):
        inside.run(0.01)


@pytest.mark.parametrize("period, message", [(0, "EERUFParams.period_s must be a positive number, got 0"),
                                             (0.01, "too short"), (float("nan"), "EERUFParams.period_s")])
def test_a_bad_sonar_period_is_refused_not_replaced(period, message):
    """Issue 30: sonar_period_s=0 silently meant 0.2 s."""
    with pytest.raises(ValueError, match=message):
        SynchroDrive(sonar_period_s=period)
