"""The robot's interface: all that the robot's own computer had (§6.4), and nothing else.

The robot's software (navigation/onboard/) is handed a :class:`RobotInterface`, never the
:class:`~twin.runtime.Twin`: the sensor vector each sensing round (the sonar's readings with
EERUF's verdicts, the odometric pose, the head's angle, the collision register), the
magnetometer's counts on request, the two HCTL-1100s through the host's driver API, the head
stepper's output register, the odometry it keeps, the clock, and the constants its programs
were written with. Ground truth, the physics and the experimenter's controls stay with the
twin; the interface keeps its links to them private and exposes only calls the robot could
make (tests/test_layers.py walks its public surface to prove it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from controllers.host_api import MotionController
from model.params import RobotParams
from twin.host import Host, OdometryEstimate, SensorVector

Behaviour = Callable[[SensorVector], None]  # called once per sensing round


@dataclass(frozen=True)
class RobotConstants:
    """The constants the robot's programs were written with (§6.3, §7.2, §7.3), from the
    parameter set, so that a change there reaches the robot's software too."""

    counts_per_m: float  # the drive encoder's calibrated E (§6.3)
    counts_per_wheel_degree: float  # the steering encoder, 30 counts a degree of wheel (§6.3)
    chip_period_s: float  # the chips' sample period (§7.2)
    head_step_rad: float  # 0.75 degrees of head per full step (§6.3)
    head_range_rad: float  # the head's 315 degrees (§6.3)
    sonar_count: int  # eight sensors (§6.3)
    sonar_reach_m: float  # what a range timer reads with no echo (§7.3)
    sonar_face_m: float  # the transducers' faces from the head's axis: where a range is measured from
    sonar_mode: str  # the modules' mode the software set: "long" or "short" (§7.3)

    @classmethod
    def from_params(cls, params: RobotParams, sonar_mode: str) -> "RobotConstants":
        return cls(counts_per_m=params.odometry.counts_per_m,
                   counts_per_wheel_degree=params.steering.counts_per_wheel_degree,
                   chip_period_s=params.controller.chip_period_s,
                   head_step_rad=math.radians(params.head_degrees_per_step()),
                   head_range_rad=math.radians(params.head.range_deg),
                   sonar_count=params.head.sonar_count, sonar_reach_m=params.head.sonar_reach_m,
                   sonar_face_m=params.sonar_face_radius_m(), sonar_mode=sonar_mode)

    def velocity_register(self, speed_m_s: float) -> int:
        """The drive chip's velocity register (counts per sample) nearest ``speed_m_s``."""
        return round(speed_m_s * self.counts_per_m * self.chip_period_s)


class RobotInterface:
    """The robot's computer's view of its hardware. Made by the twin (``twin.robot``)."""

    __slots__ = ("_host", "_clock", "_step_head", "_read_magnetometer", "constants")

    def __init__(self, host: Host, clock: Callable[[], float], step_head: Callable[[int], None],
                 read_magnetometer: Callable[[Callable[[int, int], None]], None], constants: RobotConstants):
        self._host, self._clock = host, clock
        self._step_head, self._read_magnetometer = step_head, read_magnetometer
        self.constants = constants

    # the clock and the behaviour hook
    @property
    def time_s(self) -> float:
        """The robot's clock (s since power-up)."""
        return self._clock()

    def install(self, behaviour: Behaviour | None) -> None:
        """Run ``behaviour(sensor_vector)`` once per sensing round (None: no behaviour)."""
        self._host.behaviour = behaviour

    # the chips, through the host's driver API (controllers/host_api.py)
    @property
    def drive(self) -> MotionController:
        return self._host.drive

    @property
    def steering(self) -> MotionController:
        return self._host.steering

    def wheel_angle(self) -> float:
        """The wheels' direction relative to the chassis (rad), from the steering chip."""
        return self._host.wheel_angle()

    # the odometry the host keeps
    @property
    def odometry(self) -> OdometryEstimate:
        return self._host.odometry

    def reset_odometry(self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float | None = None) -> None:
        self._host.reset_odometry(x_m, y_m, theta_rad)

    # the head stepper (its output register, stepped by software)
    @property
    def head_steps(self) -> int:
        """The head's position in steps, as the software counted them."""
        return self._host.head.step_index

    def head_angle(self) -> float:
        return self._host.head_angle()

    def step_head(self, steps: int) -> None:
        """Step the head ``steps`` full steps (signed) at the host's stepping rate."""
        self._step_head(steps)

    # the collision register
    @property
    def collision_bits(self) -> int:
        return self._host.collision_bits

    def clear_collision(self) -> None:
        self._host.clear_collision()

    # the magnetometer's counters
    def read_magnetometer(self, on_counts: Callable[[int, int], None]) -> None:
        """Start a 40 ms count (§6.4.7); ``on_counts(A, B)`` when the window closes."""
        self._read_magnetometer(on_counts)
