"""The compiled loop's components own their records (twin/inner_loop.py): each Python object is
a view over the record the loop reads, so a parameter set on the object is what the loop uses;
the replay drives each component's Python view from the same inputs as the loop and finds every
field of its record equal after each step."""

import dataclasses
import functools
import inspect
import math
import re
from pathlib import Path

import numpy as np
import pytest

from controllers.compiled import record_array
from controllers.hctl1100 import HCTL1100
from controllers.motors import DCMotor, HBridge
from controllers.stepper import StepperMotor
from twin.host import OdometryEstimate, odometry_interrupt
from twin.runtime import Twin, TwinConfig
from twin.sensors.bumpers import Bumpers

ROOT = Path(__file__).resolve().parents[1]
REPLAY_STEPS = 600  # 0.6 s: the drive accelerating, the wheels turning, the head stepping


def _busy_twin() -> Twin:
    twin = Twin(TwinConfig(arena="rectangle", drive_case="3", start_pose=(-0.5, 0.0, 0.0), seed=3))
    twin.hardware.drive.trapezoidal_move(round(0.3 * twin.params.odometry.counts_per_m), 4, 5)
    twin.hardware.steering.move_to(450)
    twin.step_head(6)
    return twin


def _record_copy(record: np.void) -> np.void:
    array = np.zeros(1, dtype=record.dtype)
    array[0] = record
    return array[0]


def _copy(component):
    """A fresh Python view of ``component``'s class holding a copy of its record."""
    clone = object.__new__(type(component))
    for name in getattr(type(component), "__slots__", ()):
        if hasattr(component, name):
            setattr(clone, name, getattr(component, name))
    if hasattr(component, "__dict__"):
        clone.__dict__.update(component.__dict__)
    clone.record = _record_copy(component.record)
    return clone


def _same_record(a, b) -> bool:
    """Every field of two records equal (bit for bit)."""
    return a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _replay(twin: Twin, steps: int) -> dict[str, int]:
    """Step the twin one physics step at a time; before each, copy each motor's record into a
    fresh Python view and drive the view with the inputs the loop had (the chips' outputs, the
    head's phases, the joint's angle and speed); compare the torque with the loop's control and
    the view's record with the loop's. Returns the mismatches per component."""
    m = twin._model
    dt = m.opt.timestep
    q = {n: int(m.joint(n).qposadr[0]) for n in ("steer_motor", "head_motor")}
    v = {n: int(m.joint(n).dofadr[0]) for n in ("drive_motor", "steer_motor", "head_motor")}
    act = {n: m.actuator(n).id for n in ("drive_motor", "steer_motor", "head_motor")}
    misses = {"dc_motor": 0, "steer_stepper": 0, "head_stepper": 0, "bumpers": 0, "encoders": 0}
    for _ in range(steps):
        qpos, qvel = twin._data.qpos.copy(), twin._data.qvel.copy()
        motor, bridge = _copy(twin._dc_motor), _copy(twin._bridge)
        steer, head = _copy(twin._steer_stepper), _copy(twin._head_stepper)
        bumpers = _copy(twin._bumpers)
        sample = twin._scheduler.steps % twin.chip_sample_steps == 0
        if sample:
            counts = (twin._encoders.odometry_counts(twin._data), twin._encoders.steering_counts(twin._data))
            bumpers.poll(twin._data)
        twin.step()
        ctrl = twin._data.ctrl
        drive_torque = (motor.torque(bridge, twin.hardware.drive_chip.pwm_duty, qvel[v["drive_motor"]], dt)
                        + motor.friction_relief(qvel[v["drive_motor"]]))
        misses["dc_motor"] += not (drive_torque == ctrl[act["drive_motor"]]
                                   and _same_record(motor.record, twin._dc_motor.record)
                                   and _same_record(bridge.record, twin._bridge.record))
        steer_torque = steer.torque_from_phases(twin.hardware.steer_chip.phases, twin.hardware.steer_chip.pwm_duty,
                                                qpos[q["steer_motor"]], qvel[v["steer_motor"]], dt)
        misses["steer_stepper"] += not (steer_torque == ctrl[act["steer_motor"]]
                                        and _same_record(steer.record, twin._steer_stepper.record))
        head_torque = head.torque_from_phases(twin._head_driver.phases, 1.0, qpos[q["head_motor"]],
                                              qvel[v["head_motor"]], dt)
        misses["head_stepper"] += not (head_torque == ctrl[act["head_motor"]]
                                       and _same_record(head.record, twin._head_stepper.record))
        if sample:
            misses["bumpers"] += not _same_record(bumpers.record, twin._bumpers.record)
            chips = (twin.hardware.drive_chip.counter, twin.hardware.steer_chip.counter)
            misses["encoders"] += chips != tuple(c & 0xFFFFFF for c in counts)
    return misses


def test_every_component_replayed_through_its_python_view_matches_the_loop_field_for_field():
    twin = _busy_twin()
    assert _replay(twin, REPLAY_STEPS) == {"dc_motor": 0, "steer_stepper": 0, "head_stepper": 0, "bumpers": 0,
                                           "encoders": 0}
    assert twin.hardware.drive_chip.command != 0 and twin.hardware.head.step_index != 0  # something moved
    assert abs(twin._dc_motor.current_a) > 0 and twin._steer_stepper.currents.any()


def test_the_host_odometry_replayed_from_the_chips_matches_the_loop_field_for_field():
    """The loop's encoder interrupt against the host's Python call of it, from the same chips."""
    twin = _busy_twin()
    twin.run_for(0.3)
    replayed = _copy(twin.robot.odometry)
    drive, steering = HCTL1100("drive"), HCTL1100("steering")
    interrupts = twin.robot.odometry.interrupts
    for _ in range(400):
        before, head = _record_copy(twin.robot.odometry.record), twin._host.head_angle()
        twin.step()
        if twin.robot.odometry.interrupts != before["interrupts"]:
            replayed.record = before
            replayed.record["head_angle_now_rad"] = head  # as the twin sets it before running the loop
            # the chips as the loop sampled them this step, and the interrupt at the step's time
            drive.record, steering.record = _record_copy(twin.hardware.drive_chip.record), _record_copy(twin.hardware.steer_chip.record)
            t = (twin._scheduler.steps - 1) * twin._model.opt.timestep
            odometry_interrupt(replayed.record, drive.record, steering.record, t)
            assert _same_record(replayed.record, twin.robot.odometry.record)
    assert twin.robot.odometry.interrupts > interrupts + 3


@functools.lru_cache(maxsize=None)
def _plain_trace() -> np.ndarray:
    return _drive_trace()


def _drive_trace(change=None, seconds: float = 0.3) -> np.ndarray:
    twin = _busy_twin()
    if change is not None:
        change(twin)
    _, ctrl, qpos = twin.experimenter.trace(seconds)
    return np.hstack([ctrl, qpos])


@pytest.mark.parametrize("name, change", [
    ("bridge.off_state", lambda t: setattr(t._bridge, "off_state", "drive")),
    ("bridge.supply_voltage_v", lambda t: setattr(t._bridge, "supply_voltage_v", 10.0)),
    ("dc_motor.resistance_ohm", lambda t: setattr(t._dc_motor, "resistance_ohm", 2 * t._dc_motor.resistance_ohm)),
    ("dc_motor.gearbox_breakaway_nm", lambda t: setattr(t._dc_motor, "gearbox_breakaway_nm", 2 * t._dc_motor.gearbox_breakaway_nm)),
    ("steer_stepper.phase_resistance_ohm", lambda t: setattr(t._steer_stepper, "phase_resistance_ohm", 40.0)),
    ("head_stepper.params", lambda t: setattr(t._head_stepper, "params",
                                              dataclasses.replace(t._head_stepper.params, detent_torque_nm=0.03))),
    ("encoders.odometry_counts_per_rad", lambda t: setattr(t._encoders, "odometry_counts_per_rad",
                                                           1.01 * t._encoders.odometry_counts_per_rad)),
])
def test_a_parameter_set_on_a_component_is_what_the_loop_uses(name, change):
    """Set through the Python object after the twin is made: the run changes, and the replay of
    the object's own Python view still matches the loop (so the loop used the new value)."""
    assert not np.array_equal(_plain_trace(), _drive_trace(change)), f"{name} set on the object changed nothing"
    twin = _busy_twin()
    change(twin)
    assert sum(_replay(twin, 100).values()) == 0


def _bumps_driving_into_a_wall(threshold_n: float | None) -> int:
    twin = Twin(TwinConfig(arena="rectangle", start_pose=(0.95, 0.0, 0.0)))
    if threshold_n is not None:
        twin._bumpers.threshold_n = threshold_n
    twin.hardware.drive.set_integral_velocity(4, acceleration_reg=64)
    twin.run_for(2.5)
    return twin.robot.collision_bits


def test_the_bumpers_threshold_set_on_the_object_is_what_the_loop_uses():
    assert _bumps_driving_into_a_wall(None) != 0
    assert _bumps_driving_into_a_wall(1e6) == 0


def test_each_stepper_has_its_own_record():
    twin = Twin()
    twin._head_stepper.phase_resistance_ohm = 45.0
    assert twin._steer_stepper.phase_resistance_ohm == twin.params.stepper.phase_resistance_ohm
    assert twin._head_stepper.record["phase_resistance_ohm"] == 45.0
    assert twin._head_stepper.record["decay"] == math.exp(-twin._model.opt.timestep * 45.0
                                                         / twin._head_stepper.params.phase_inductance_h)
    assert twin._steer_stepper.record is not twin._head_stepper.record


@pytest.mark.parametrize("set_bad, message", [
    (lambda t: setattr(t._bridge, "off_state", "float"), "off-state must be 'drive' or 'coast'"),
    (lambda t: setattr(t._dc_motor, "resistance_ohm", -1.0), "DCMotor.resistance_ohm must be a positive number"),
    (lambda t: setattr(t._dc_motor, "inductance_h", math.nan), "DCMotor.inductance_h must be a finite number"),
    (lambda t: setattr(t._steer_stepper, "phase_resistance_ohm", 0.0), "phase_resistance_ohm"),
    (lambda t: setattr(t._bumpers, "threshold_n", math.inf), "Bumpers.threshold_n must be a positive number"),
    (lambda t: setattr(t._sonar, "params", t._sonar.params), "SonarArray.params is fixed once the sonar is made"),
])
def test_a_bad_or_too_late_parameter_is_refused_with_a_clear_error(set_bad, message):
    twin = Twin()
    with pytest.raises((ValueError, AttributeError), match=message):
        set_bad(twin)


def test_the_loop_and_kernels_take_a_handful_of_arguments_and_no_numbered_field_constants():
    """DEVELOPERS: kernels take a few records; fields are reached by name."""
    import twin.inner_loop as inner_loop
    import twin.sensors.sonar_kernels as sonar_kernels

    for module in (inner_loop, sonar_kernels):
        for name, function in vars(module).items():
            py = getattr(function, "py_func", function)
            if inspect.isfunction(py) and py.__module__ == module.__name__:
                assert len(inspect.signature(py).parameters) <= 10, name
    numbered = re.compile(r"^\s*\(?([A-Z]+_[A-Z_]+,\s*)+[^=]*= range\(", re.M)
    for path in list((ROOT / "twin").rglob("*.py")) + list((ROOT / "controllers").rglob("*.py")):
        assert not numbered.search(path.read_text()), path


def test_the_views_are_over_records_the_loop_holds():
    twin = Twin()
    drives, sensors = twin._drives, twin._sensors
    held = {"bridge": twin._bridge, "dc_motor": twin._dc_motor, "steer_stepper": twin._steer_stepper,
            "head_stepper": twin._head_stepper, "drive_chip": twin.hardware.drive_chip, "steer_chip": twin.hardware.steer_chip}
    for name, component in held.items():
        assert getattr(drives, name) is record_array(component.record), name
    for name, component in {"encoders": twin._encoders, "bumpers": twin._bumpers, "odometry": twin.robot.odometry}.items():
        assert getattr(sensors, name) is record_array(component.record), name
    for view in (HBridge(), DCMotor(0.1, 1.0), StepperMotor(twin.params.stepper), Bumpers(twin._model),
                 OdometryEstimate()):
        assert view.record.dtype.names  # a structured record, its fields named


def test_the_chip_signals_the_loop_logs_are_the_chips_own():
    """The recorder's position and PWM come from the loop, computed by the chips' own code."""
    twin = Twin()
    twin.hardware.steering.move_to(-300)  # a negative counter: the signed position matters
    rows = []
    twin.log_chip_signals(1, lambda times, log: rows.append(log))
    twin.run_for(0.2)
    twin.flush_chip_signals()
    last = np.concatenate(rows)[-1]
    for name, chip in (("drive", twin.hardware.drive_chip), ("steering", twin.hardware.steer_chip)):
        assert last[f"{name}_position"] == chip.actual_position and last[f"{name}_command"] == chip.command
        assert last[f"{name}_pwm_duty"] == chip.pwm_duty and last[f"{name}_motor_command"] == chip.motor_command
    assert last["steering_position"] < 0
