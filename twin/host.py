"""The host: the 29K's software in the thesis's terms (§6.4, §6.5).

It sees only what the robot's software saw: the two chips' registers, the collision register,
the magnetometer's counters, the sonar readings and its own head-step count. From them it
keeps the odometric pose (integrated at an encoder interrupt every n pulses from the drive
chip's forward position and the steering chip's wheel angle), the head's angle, the collision
state (stopping the drive through LIMIT), and it calls the behaviour hook once per sensing
round with the sensor vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from controllers.head_stepper import HeadStepperDriver
from controllers.hctl1100 import State
from controllers.host_api import MotionController
from model.params import RobotParams
from twin.sensors.bumpers import Bumpers
from twin.sensors.eeruf import SensingRound

ODOMETRY_INTERRUPT_PULSES = 8  # CHOSEN: channel A interrupts every 8 pulses = 32 counts = 3.0 mm (§6.4.3)


@dataclass
class OdometryEstimate:
    """The host's pose estimate in the frame of the run's start: x, y (m); the chassis's angle
    (theta_b, rad: zero unless a correction from the magnetometer has moved it, §8.2); the
    wheels' direction relative to the chassis (rad); the head's angle relative to the chassis
    (rad)."""

    x_m: float = 0.0
    y_m: float = 0.0
    theta_rad: float = 0.0
    wheel_angle_rad: float = 0.0
    head_angle_rad: float = 0.0
    distance_m: float = 0.0
    interrupts: int = 0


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
    behaviour: Callable[[SensorVector, "Host"], None] | None = None
    on_collision: Callable[[int, "Host"], None] | None = None
    collision_bits: int = 0
    rounds: list[SensingRound] = field(default_factory=list)
    keep_rounds: bool = True

    def __post_init__(self) -> None:
        self._counts_per_m = self.params.odometry.counts_per_m
        self._wheel_rad_per_count = 2 * math.pi / self.params.steering.encoder_counts_per_rev / self.params.steering.gear_ratio
        self.interrupt_counts = 4 * ODOMETRY_INTERRUPT_PULSES
        self.last_interrupt_position = self.drive.read_position()
        self._velocity = (0.0, 0.0)
        self._velocity_anchor = (0.0, 0.0, 0.0)  # x, y, t

    # ------------------------------------------------------------------ odometry

    def wheel_angle(self) -> float:
        """The wheels' direction relative to the chassis from the steering chip (§6.4.4)."""
        return self.steering.read_position() * self._wheel_rad_per_count

    def head_angle(self) -> float:
        """The head's angle from the steps the software has made (0.75 degrees each)."""
        return math.radians(self.params.head_degrees_per_step()) * self.head.step_index

    def interrupt_due(self) -> bool:
        """Whether the drive chip's counter has moved n pulses since the last interrupt (the
        twin's compiled loop makes the same test at every drive-chip sample)."""
        return abs(self.drive.chip.actual_position - self.last_interrupt_position) >= self.interrupt_counts

    def odometry_interrupt(self, t: float) -> None:
        """The encoder's interrupt (every n pulses): integrate the step since the last one."""
        position = self.drive.read_position()
        angle = self.wheel_angle()
        step = (position - self.last_interrupt_position) / self._counts_per_m
        self.last_interrupt_position = position
        o = self.odometry
        o.x_m += step * math.cos(angle + o.theta_rad)
        o.y_m += step * math.sin(angle + o.theta_rad)
        o.distance_m += abs(step)
        o.wheel_angle_rad = angle
        o.head_angle_rad = self.head_angle()
        o.interrupts += 1
        x0, y0, t0 = self._velocity_anchor
        if t - t0 >= 0.05:
            self._velocity = ((o.x_m - x0) / (t - t0), (o.y_m - y0) / (t - t0))
            self._velocity_anchor = (o.x_m, o.y_m, t)

    def velocity(self) -> tuple[float, float]:
        """The host's velocity estimate (m/s) from its odometry, for EERUF's compensation."""
        return self._velocity

    def sensor_axis_angle(self, sensor: int) -> float:
        """Sensor ``sensor``'s direction in the odometric frame: its place on the head plus the
        head's angle plus the chassis's estimated angle (zero, as synchro-drive intends, until a
        correction says otherwise)."""
        return self.odometry.theta_rad + self.head_angle() + sensor * math.pi / 4

    def reset_odometry(self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float | None = None) -> None:
        """Set the pose estimate (a correction, or a new start); the chassis angle kept unless given."""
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
            self.behaviour(vector, self)
