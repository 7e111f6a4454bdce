"""The twin's compiled inner loop: everything that runs every physics step or every chip sample,
and MuJoCo's own step, in one compiled function (issue 12).

Per physics step of ``dt``: at every ``chip_sample_steps``-th step the two HCTL-1100s sample
their encoders (the chips' own compiled :func:`controllers.hctl1100.sample_chip`), the host's
encoder-interrupt condition and the bumpers' microswitches are tested; then the H-bridge and DC
motor (with the gearbox's Stribeck relief), the steering stepper and the head stepper give their
torques (the compiled kernels of ``controllers/``), the tyres' contact patches theirs where the
spin resistance is modelled there (twin/tyre_patch.py), and ``mj_step`` advances the physics,
called straight from compiled code.
MuJoCo's warning counters are checked after every step. The host's encoder interrupt (every 8
pulses, twin/host.py) runs here too, compiled.

Python is entered only when something is due there: an event of the scheduler (a sonar
round, a behaviour, the magnetometer's window, logging), a newly pressed bumper, a MuJoCo
warning, or the end of the requested steps. The loop returns
the reason, and the caller (:class:`twin.runtime.Twin`) handles it and calls again.

The sonar's bursts are made here too, at the times EERUF queued them (the fan of rays cast against
the arena's static geometry, twin/sensors/ray_caster.py, and the echoes at every listening
receiver, compiled); EERUF reads the range timers when each round closes (twin/sensors/eeruf.py).

What the loop reads and writes is the components' own records (numpy structured scalars, read
by field name; twin/README.md lists them): the chips', the H-bridge's, the DC motor's, each
stepper's, the encoders', the bumpers', the host's odometry, the tyres' patches, the sonar's and EERUF's firing
queue, grouped in the named tuples below, and the loop's own :data:`LOOP_RECORD`. Each
component's Python class is a view over its record, so what is set on the object is what the
loop uses.

Order within a step (the twin's one rule): the chips sample first, then the host's encoder
interrupt and collision handling, then the sonar bursts due, then the scheduler's events due at that
step, then the motors and the physics.

Why numba and not a C extension: the project already compiles its sonar and stepper kernels
with numba; the chips' register arithmetic stays Python-readable and is the same source for the
unit tests and the loop; ``mj_step`` is reached through libmujoco's exported symbol (LLVM
resolves it by name, so the compiled loop is cached like any other) with the addresses of the
bindings' ``MjModel``/``MjData``; no compiler or build step is needed on the user's machine.
Numba is set for the generic x86-64 target (controllers/compiled.py), so results do not depend
on the processor.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.compiled import njit
from controllers.hctl1100 import MASK24, pwm_duty, sample_chip, to_signed
from controllers.motors import dc_motor_torque, gearbox_relief
from controllers.stepper import phase_torque, phase_volts
from twin.host import interrupt_due, odometry_interrupt
from twin.mujoco_c import mj_step
from twin.sensors.bumpers import poll_bumpers
from twin.sensors.encoders import odometry_count, steering_count
from twin.sensors.sonar_kernels import fire_due
from twin.tyre_patch import apply_patches

# Why the loop returned.
DONE, HOST, EVENTS, WARNING = 0, 1, 2, 3

# The loop's own record, shared with the caller (twin.runtime.Twin): the step and the handshake
# (the step to stop at, the next scheduler event's step, the head's phases, the bumps newly
# latched, the rows traced and the chip signals logged), then the clock and where the three motors
# sit in the model (qpos and qvel addresses, actuators).
LOOP_RECORD = np.dtype([
    ("step", np.int64), ("sampled", np.bool_), ("stop_step", np.int64), ("event_step", np.int64),
    ("head_phases", np.int64), ("new_bumps", np.int64), ("trace_row", np.int64), ("signal_every", np.int64),
    ("signal_count", np.int64), ("signal_rows", np.int64),
    ("timestep_s", np.float64), ("chip_sample_steps", np.int64),
    ("drive_speed_address", np.int64), ("drive_actuator", np.int64),
    ("steer_angle_address", np.int64), ("steer_speed_address", np.int64), ("steer_actuator", np.int64),
    ("head_angle_address", np.int64), ("head_speed_address", np.int64), ("head_actuator", np.int64),
])

# A row of the chip-signal log (for recorders), every few chip samples: the step, then each
# chip's command, its signed 24-bit counter (the position), its motor command and its PWM duty.
SIGNAL_ROW = np.dtype([("step", np.int64)] + [
    (f"{chip}_{signal}", np.float64 if signal == "pwm_duty" else np.int64)
    for chip in ("drive", "steering") for signal in ("command", "position", "motor_command", "pwm_duty")])

NEVER = 1 << 62  # a step no run reaches


class Drives(NamedTuple):
    """The chips' records and the records of the motors they drive (each as its one-element
    array, controllers.compiled.record_array: the loop reads ``[0]``)."""

    drive_chip: np.ndarray
    steer_chip: np.ndarray
    bridge: np.ndarray
    dc_motor: np.ndarray
    steer_stepper: np.ndarray
    head_stepper: np.ndarray


class Sensors(NamedTuple):
    """The records of the sensors the loop reads and of the host's odometry it updates (each as
    its one-element array)."""

    encoders: np.ndarray
    bumpers: np.ndarray
    odometry: np.ndarray


class Trace(NamedTuple):
    """What the loop writes for the caller: every step's controls and ``qpos`` (as many rows as
    given; none: no trace), and the chip-signal log (:data:`SIGNAL_ROW`)."""

    ctrl: np.ndarray
    qpos: np.ndarray
    signals: np.ndarray


@njit(cache=True)
def _log_chip_signals(loop, signals, drive, steer, step: int) -> bool:
    """Every ``loop.signal_every``-th chip sample, note both chips' signals; True when the log is full."""
    if loop.signal_every <= 0:
        return False
    loop.signal_count += 1
    if loop.signal_count < loop.signal_every:
        return False
    loop.signal_count = 0
    row = signals[loop.signal_rows]
    row.step = step
    row.drive_command, row.drive_position = drive.command, to_signed(drive.counter, 24)
    row.drive_motor_command, row.drive_pwm_duty = drive.motor_command, pwm_duty(drive)
    row.steering_command, row.steering_position = steer.command, to_signed(steer.counter, 24)
    row.steering_motor_command, row.steering_pwm_duty = steer.motor_command, pwm_duty(steer)
    loop.signal_rows += 1
    return loop.signal_rows >= signals.shape[0]


@njit(cache=True)
def advance(mj, loop_record, drives, sensors, patch_record, firing, sonar, store, trace) -> int:
    """Run physics steps from ``loop.step`` until one needs Python (module docstring); return
    the reason (DONE, HOST, EVENTS, WARNING). ``loop_record`` (:data:`LOOP_RECORD`, as its
    one-element array) carries the step
    and the handshake (HOST: a bump, or a full chip-signal log); ``mj`` is the model and data
    (twin.mujoco_c.MjViews), ``drives`` and ``sensors`` the components' records, ``patch_record``
    the tyres' contact patches (twin.tyre_patch, as its one-element array; none modelled:
    nothing applied), ``firing``,
    ``sonar`` and ``store`` EERUF's firing queue (the host's pose estimate, which its firings
    note, copied in from the odometry record as the run starts), the sonar and its arrival store
    (sonar_kernels.fire_due), ``trace`` what the loop writes for the caller."""
    loop = loop_record[0]
    patches = patch_record[0]
    step = loop.step
    dt = loop.timestep_s
    sample_steps = loop.chip_sample_steps
    drive, steer = drives.drive_chip[0], drives.steer_chip[0]
    bridge, dc_motor = drives.bridge[0], drives.dc_motor[0]
    steer_stepper, head_stepper = drives.steer_stepper[0], drives.head_stepper[0]
    encoders, bumpers, odometry = sensors.encoders[0], sensors.bumpers[0], sensors.odometry[0]
    q = firing.state[0]
    # the host's pose estimate as this run starts, which the firings made in it note
    q.x_m, q.y_m, q.theta_rad, q.head_angle_rad = odometry.x_m, odometry.y_m, odometry.theta_rad, \
        odometry.head_angle_now_rad
    qpos, qvel, ctrl, warnings = mj.qpos, mj.qvel, mj.ctrl, mj.warnings
    reason = DONE
    while True:
        if step >= loop.stop_step:
            reason = DONE
            break
        if step % sample_steps == 0 and not loop.sampled:
            loop.sampled = True
            sample_chip(steer, steering_count(encoders, qpos) & MASK24)
            sample_chip(drive, odometry_count(encoders, qpos) & MASK24)
            log_full = _log_chip_signals(loop, trace.signals, drive, steer, step)
            if interrupt_due(odometry, drive):
                odometry_interrupt(odometry, drive, steer, step * dt)
            loop.new_bumps = poll_bumpers(bumpers, mj.sensordata)
            if loop.new_bumps or log_full:
                reason = HOST
                break
        if q.head < q.tail and firing.queue[q.head].time_s <= (step + 0.5) * dt:  # a burst due
            fire_due((step + 0.5) * dt, firing, mj, sonar, store)
        if step >= loop.event_step:
            reason = EVENTS
            break
        drive_speed = qvel[loop.drive_speed_address]
        ctrl[loop.drive_actuator] = (dc_motor_torque(dc_motor, bridge, pwm_duty(drive), drive_speed, dt)
                                     + gearbox_relief(dc_motor, drive_speed))
        ctrl[loop.steer_actuator] = phase_torque(steer_stepper, steer.phases, phase_volts(steer_stepper, pwm_duty(steer)),
                                                 qpos[loop.steer_angle_address], qvel[loop.steer_speed_address])
        ctrl[loop.head_actuator] = phase_torque(head_stepper, loop.head_phases,
                                                phase_volts(head_stepper, 1.0),  # the register: full on
                                                qpos[loop.head_angle_address], qvel[loop.head_speed_address])
        apply_patches(patches, qvel, mj.xmat, mj.sensordata, mj.xfrc_applied)
        mj_step(mj.model_address, mj.data_address)
        step += 1
        loop.sampled = False
        row = loop.trace_row
        if row < trace.ctrl.shape[0]:
            trace.ctrl[row, :] = ctrl
            trace.qpos[row, :] = qpos
            loop.trace_row = row + 1
        warned = False
        for i in range(warnings.shape[0]):
            if warnings[i] != 0:
                warned = True
        if warned:
            reason = WARNING
            break
    loop.step = step
    return reason
