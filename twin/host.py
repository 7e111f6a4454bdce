"""The host: the 29K's software in the thesis's terms (§6.4, §6.5).

It sees only what the robot's software saw: the two chips' registers, the collision register,
the magnetometer's counters, the sonar readings and its own head-step count. From them it
keeps the odometric pose (integrated at an encoder interrupt every n pulses from the drive
chip's forward position and the steering chip's wheel angle: the compiled
:func:`odometry_interrupt`, which the twin's inner loop runs at the drive chip's samples), the head's angle, the collision
state (stopping the drive through LIMIT), and it calls the behaviour hook once per sensing
round with the sensor vector.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from model.checks import finite_number
from controllers.compiled import new_record, njit, record_property
from controllers.head_stepper import HeadStepperDriver
from controllers.hctl1100 import MASK24, State, to_signed
from controllers.host_api import MotionController
from model.params import RobotParams
from twin.sensors.bumpers import Bumpers
from twin.sensors.eeruf import SensingRound
from twin.sensors.sonar_kernels import sensor_axis_angle

HEAD_STEP_RATE_STEPS_PER_S = 100.0  # CHOSEN: the host's head-stepping rate (full steps per second)
KEPT_ROUNDS = 600  # CHOSEN: two minutes of rounds at EERUF's 200 ms default
ODOMETRY_INTERRUPT_PULSES = 8  # CHOSEN: channel A interrupts every 8 pulses = 32 counts = 3.0 mm (§6.4.3)


VELOCITY_WINDOW_S = 0.05  # CHOSEN: the velocity estimate for EERUF spans at least this long

# The host's odometry record: its pose estimate and velocity estimate, what the encoder interrupt
# keeps between interrupts, and the interrupt's constants (the twin's compiled loop runs the
# interrupt on it).
ODOMETRY_RECORD = np.dtype([
    ("x_m", np.float64), ("y_m", np.float64), ("theta_rad", np.float64), ("wheel_angle_rad", np.float64),
    ("head_angle_rad", np.float64), ("distance_m", np.float64), ("interrupts", np.int64),
    ("velocity_x_m_s", np.float64), ("velocity_y_m_s", np.float64), ("anchor_x_m", np.float64),
    ("anchor_y_m", np.float64), ("anchor_t_s", np.float64),
    ("last_position", np.int64),  # the drive chip's position at the last interrupt (counts)
    ("head_angle_now_rad", np.float64),  # the head's angle from its step count, set before each run of the loop
    ("counts_per_m", np.float64), ("wheel_rad_per_count", np.float64),
    ("interrupt_counts", np.int64),  # the drive chip's counts between interrupts
])


class OdometryEstimate:
    """The host's pose estimate in the frame of the run's start: x, y (m); the chassis's angle
    (theta_b, rad: zero unless a correction from the magnetometer has moved it, §8.2); the
    wheels' direction relative to the chassis (rad); the head's angle relative to the chassis
    (rad); the distance driven and the interrupts counted. A view over :attr:`record`
    (:data:`ODOMETRY_RECORD`)."""

    PUBLIC = ("x_m", "y_m", "theta_rad", "wheel_angle_rad", "head_angle_rad", "distance_m", "interrupts")

    def __init__(self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float = 0.0):
        self.record = new_record(ODOMETRY_RECORD)
        self.x_m, self.y_m, self.theta_rad = x_m, y_m, theta_rad

    def _values(self) -> tuple:
        return tuple(getattr(self, name) for name in self.PUBLIC)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, OdometryEstimate) and self._values() == other._values()

    def __repr__(self) -> str:
        return "OdometryEstimate(" + ", ".join(f"{n}={getattr(self, n)!r}" for n in self.PUBLIC) + ")"


for _name in OdometryEstimate.PUBLIC:
    setattr(OdometryEstimate, _name, record_property(_name, int if _name == "interrupts" else float))


@njit(cache=True)
def odometry_interrupt(odometry, drive, steering, t: float) -> None:
    """The encoder interrupt (every n pulses) on the odometry record ``odometry``: the drive
    chip's position and the steering chip's wheel angle read as the host reads them (R14H first,
    which latches each chip's counter), the step since the last interrupt integrated along the
    wheels' direction, and every VELOCITY_WINDOW_S the velocity estimate EERUF compensates with."""
    drive.latched_actual = drive.counter
    steering.latched_actual = steering.counter
    position = to_signed(drive.latched_actual & MASK24, 24)
    o = odometry
    angle = to_signed(steering.latched_actual & MASK24, 24) * o.wheel_rad_per_count
    step = (position - o.last_position) / o.counts_per_m
    o.last_position = position
    o.x_m += step * math.cos(angle + o.theta_rad)
    o.y_m += step * math.sin(angle + o.theta_rad)
    o.distance_m += abs(step)
    o.wheel_angle_rad = angle
    o.head_angle_rad = o.head_angle_now_rad
    o.interrupts += 1
    if t - o.anchor_t_s >= VELOCITY_WINDOW_S:
        o.velocity_x_m_s = (o.x_m - o.anchor_x_m) / (t - o.anchor_t_s)
        o.velocity_y_m_s = (o.y_m - o.anchor_y_m) / (t - o.anchor_t_s)
        o.anchor_x_m, o.anchor_y_m, o.anchor_t_s = o.x_m, o.y_m, t


@njit(cache=True)
def interrupt_due(odometry, drive) -> bool:
    """Whether the drive chip has counted the interrupt's pulses since the last interrupt."""
    return abs(to_signed(drive.counter, 24) - odometry.last_position) >= odometry.interrupt_counts


@dataclass
class SensorVector:
    """What a behaviour sees each round (algorithms.md): eight ranges with their confidence,
    the odometric position, the head angle, the chassis's estimated angle; the time of the round."""

    time_s: float
    ranges_m: list[float | None]
    valid: list[bool]
    x_m: float
    y_m: float
    wheel_angle_rad: float
    head_angle_rad: float
    collision_bits: int = 0
    base_angle_rad: float = 0.0

    @property
    def sensor_heading_rad(self) -> float:
        """Sensor 0's direction in the odometric frame: the chassis's estimated angle plus the head's."""
        return self.base_angle_rad + self.head_angle_rad


@dataclass
class Host:
    params: RobotParams
    drive: MotionController
    steering: MotionController
    head: HeadStepperDriver
    bumpers: Bumpers
    odometry: OdometryEstimate = field(default_factory=OdometryEstimate)
    behaviour: Callable[[SensorVector], None] | None = None
    on_collision: Callable[[int, "Host"], None] | None = None
    collision_bits: int = 0
    # the last KEPT_ROUNDS sensing rounds (bounded, so a long run's memory stays flat; a
    # subscriber to twin.hardware.sensing.rounds sees every round)
    rounds: deque[SensingRound] = field(default_factory=lambda: deque(maxlen=KEPT_ROUNDS))
    keep_rounds: bool = True  # TwinConfig.keep_rounds

    def __post_init__(self) -> None:
        record = self.odometry.record
        record["counts_per_m"] = self.params.odometry.counts_per_m
        record["wheel_rad_per_count"] = (2 * math.pi / self.params.steering.encoder_counts_per_rev
                                         / self.params.steering.gear_ratio)
        record["interrupt_counts"] = 4 * ODOMETRY_INTERRUPT_PULSES
        self.last_interrupt_position = self.drive.read_position()

    @property
    def counts_per_m(self) -> float:
        """The drive encoder's counts per metre the odometry integrates with (its record's)."""
        return float(self.odometry.record["counts_per_m"])

    @property
    def wheel_rad_per_count(self) -> float:
        """The wheels' angle per steering-encoder count (its record's)."""
        return float(self.odometry.record["wheel_rad_per_count"])

    @property
    def interrupt_counts(self) -> int:
        """The drive chip's counts between encoder interrupts (4 per pulse)."""
        return int(self.odometry.record["interrupt_counts"])

    # ------------------------------------------------------------------ odometry

    def wheel_angle(self) -> float:
        """The wheels' direction relative to the chassis from the steering chip (§6.4.4)."""
        return self.steering.read_position() * self.wheel_rad_per_count

    def head_angle(self) -> float:
        """The head's angle from the steps the software has made (0.75 degrees each)."""
        return math.radians(self.params.head_degrees_per_step()) * self.head.step_index

    @property
    def last_interrupt_position(self) -> int:
        """The drive chip's position at the last encoder interrupt (counts)."""
        return int(self.odometry.record["last_position"])

    @last_interrupt_position.setter
    def last_interrupt_position(self, position: int) -> None:
        self.odometry.record["last_position"] = position

    def odometry_interrupt(self, t: float) -> None:
        """The encoder's interrupt (every n pulses): integrate the step since the last one (the
        compiled :func:`odometry_interrupt`, which the twin's loop runs itself)."""
        self.odometry.record["head_angle_now_rad"] = self.head_angle()
        odometry_interrupt(self.odometry.record, self.drive.chip.record, self.steering.chip.record, t)

    def velocity(self) -> tuple[float, float]:
        """The host's velocity estimate (m/s) from its odometry, for EERUF's compensation."""
        record = self.odometry.record
        return float(record["velocity_x_m_s"]), float(record["velocity_y_m_s"])

    def sensor_axis_angle(self, sensor: int) -> float:
        """Sensor ``sensor``'s direction in the odometric frame: its place on the head plus the
        head's angle plus the chassis's estimated angle (zero, as synchro-drive intends, until a
        correction says otherwise)."""
        return sensor_axis_angle(self.odometry.theta_rad, self.head_angle(), sensor)

    def reset_odometry(self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float | None = None) -> None:
        """Set the pose estimate (a correction, or a new start); the chassis angle kept unless given."""
        for name, value in (("x_m", x_m), ("y_m", y_m), ("theta_rad", 0.0 if theta_rad is None else theta_rad)):
            if not finite_number(value):
                raise ValueError(f"reset_odometry's {name} must be a finite number, got {value!r}")
        self.odometry.x_m, self.odometry.y_m = x_m, y_m
        if theta_rad is not None:
            self.odometry.theta_rad = theta_rad
        self.last_interrupt_position = self.drive.read_position()

    # ----------------------------------------------------------------- collisions

    def handle_new_bumps(self, bits: int) -> None:
        """The collision interrupt: latch, stop the drive through LIMIT, tell the behaviour."""
        if not bits:
            return
        self.collision_bits |= bits
        self.drive.chip.set_limit(True)
        if self.on_collision is not None:
            self.on_collision(bits, self)

    def clear_collision(self) -> None:
        """Software resets the collision register, releases LIMIT and resumes Position
        Control holding where the robot is."""
        self.bumpers.reset()
        self.collision_bits = 0
        chip = self.drive.chip
        chip.set_limit(False)
        if chip.state == State.INIT_IDLE:
            self.drive.move_to(self.drive.read_position())
            chip.write(0x05, State.CONTROL)

    # ----------------------------------------------------------------- sensing

    def on_round(self, sensing_round: SensingRound) -> None:
        if self.keep_rounds:
            self.rounds.append(sensing_round)
        if self.behaviour is not None:
            o = self.odometry
            vector = SensorVector(sensing_round.time_s, sensing_round.ranges_m, sensing_round.valid, o.x_m, o.y_m,
                                  o.wheel_angle_rad, self.head_angle(), self.collision_bits, o.theta_rad)
            self.behaviour(vector)
