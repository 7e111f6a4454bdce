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
from controllers.compiled import njit
from controllers.head_stepper import HeadStepperDriver
from controllers.hctl1100 import I_COUNTER, I_LATCHED_ACTUAL, MASK24, State, to_signed
from controllers.host_api import MotionController
from model.params import RobotParams
from twin.sensors.bumpers import Bumpers
from twin.sensors.eeruf import SensingRound
from twin.sensors.sonar_kernels import sensor_axis_angle

KEPT_ROUNDS = 600  # CHOSEN: two minutes of rounds at EERUF's 200 ms default
ODOMETRY_INTERRUPT_PULSES = 8  # CHOSEN: channel A interrupts every 8 pulses = 32 counts = 3.0 mm (§6.4.3)


# The host's odometric state, one float each, in this order in OdometryEstimate.array (the twin's
# compiled loop runs the encoder interrupt on it).
ODOMETRY_FIELDS = ("x_m", "y_m", "theta_rad", "wheel_angle_rad", "head_angle_rad", "distance_m", "interrupts",
                   "velocity_x_m_s", "velocity_y_m_s", "anchor_x_m", "anchor_y_m", "anchor_t_s", "last_position",
                   "head_angle_now_rad")
(O_X, O_Y, O_THETA, O_WHEEL, O_HEAD, O_DISTANCE, O_INTERRUPTS, O_VX, O_VY, O_ANCHOR_X, O_ANCHOR_Y, O_ANCHOR_T,
 O_LAST_POSITION, O_HEAD_NOW) = range(len(ODOMETRY_FIELDS))
VELOCITY_WINDOW_S = 0.05  # CHOSEN: the velocity estimate for EERUF spans at least this long


class OdometryEstimate:
    """The host's pose estimate in the frame of the run's start: x, y (m); the chassis's angle
    (theta_b, rad: zero unless a correction from the magnetometer has moved it, §8.2); the
    wheels' direction relative to the chassis (rad); the head's angle relative to the chassis
    (rad); the distance driven and the interrupts counted. Backed by :attr:`array`."""

    PUBLIC = ("x_m", "y_m", "theta_rad", "wheel_angle_rad", "head_angle_rad", "distance_m", "interrupts")

    def __init__(self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float = 0.0):
        self.array = np.zeros(len(ODOMETRY_FIELDS))
        self.array[[O_X, O_Y, O_THETA]] = x_m, y_m, theta_rad

    def _values(self) -> tuple:
        return tuple(getattr(self, name) for name in self.PUBLIC)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, OdometryEstimate) and self._values() == other._values()

    def __repr__(self) -> str:
        return "OdometryEstimate(" + ", ".join(f"{n}={getattr(self, n)!r}" for n in self.PUBLIC) + ")"


def _odometry_property(index: int, kind: type) -> property:
    return property(lambda self: kind(self.array[index]), lambda self, value: self.array.__setitem__(index, value))


for _index, _name in enumerate(ODOMETRY_FIELDS[:7]):
    setattr(OdometryEstimate, _name, _odometry_property(_index, int if _name == "interrupts" else float))


@njit(cache=True)
def odometry_interrupt(odometry, drive, steering, t: float, counts_per_m: float, wheel_rad_per_count: float) -> None:
    """The encoder interrupt (every n pulses): the drive chip's position and the steering chip's
    wheel angle read as the host reads them (R14H first, which latches each chip's counter), the
    step since the last interrupt integrated along the wheels' direction, and every
    VELOCITY_WINDOW_S the velocity estimate EERUF compensates with."""
    drive[I_LATCHED_ACTUAL] = drive[I_COUNTER]
    steering[I_LATCHED_ACTUAL] = steering[I_COUNTER]
    position = to_signed(drive[I_LATCHED_ACTUAL] & MASK24, 24)
    angle = to_signed(steering[I_LATCHED_ACTUAL] & MASK24, 24) * wheel_rad_per_count
    o = odometry
    step = (position - o[O_LAST_POSITION]) / counts_per_m
    o[O_LAST_POSITION] = position
    o[O_X] += step * math.cos(angle + o[O_THETA])
    o[O_Y] += step * math.sin(angle + o[O_THETA])
    o[O_DISTANCE] += abs(step)
    o[O_WHEEL] = angle
    o[O_HEAD] = o[O_HEAD_NOW]
    o[O_INTERRUPTS] += 1
    if t - o[O_ANCHOR_T] >= VELOCITY_WINDOW_S:
        o[O_VX] = (o[O_X] - o[O_ANCHOR_X]) / (t - o[O_ANCHOR_T])
        o[O_VY] = (o[O_Y] - o[O_ANCHOR_Y]) / (t - o[O_ANCHOR_T])
        o[O_ANCHOR_X], o[O_ANCHOR_Y], o[O_ANCHOR_T] = o[O_X], o[O_Y], t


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
    # the last KEPT_ROUNDS sensing rounds (bounded, so a long run's memory stays flat; a round
    # listener of the twin sees every round)
    rounds: deque[SensingRound] = field(default_factory=lambda: deque(maxlen=KEPT_ROUNDS))
    keep_rounds: bool = True

    def __post_init__(self) -> None:
        self.counts_per_m = self.params.odometry.counts_per_m
        self.wheel_rad_per_count = 2 * math.pi / self.params.steering.encoder_counts_per_rev / self.params.steering.gear_ratio
        self.interrupt_counts = 4 * ODOMETRY_INTERRUPT_PULSES
        self.last_interrupt_position = self.drive.read_position()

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
        return int(self.odometry.array[O_LAST_POSITION])

    @last_interrupt_position.setter
    def last_interrupt_position(self, position: int) -> None:
        self.odometry.array[O_LAST_POSITION] = position

    def odometry_interrupt(self, t: float) -> None:
        """The encoder's interrupt (every n pulses): integrate the step since the last one (the
        compiled :func:`odometry_interrupt`, which the twin's loop runs itself)."""
        self.odometry.array[O_HEAD_NOW] = self.head_angle()
        odometry_interrupt(self.odometry.array, self.drive.chip.state_array, self.steering.chip.state_array, t,
                           self.counts_per_m, self.wheel_rad_per_count)

    def velocity(self) -> tuple[float, float]:
        """The host's velocity estimate (m/s) from its odometry, for EERUF's compensation."""
        return float(self.odometry.array[O_VX]), float(self.odometry.array[O_VY])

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
