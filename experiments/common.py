"""Helpers shared by the experiments: recording a chip's signals at its own rate, steering and
driving through the chips, the sensor vector a mapping behaviour works from, the magnetometer."""

from __future__ import annotations

import math

from dataclasses import dataclass, field

import numpy as np

from controllers.hctl1100 import HCTL1100
from twin.runtime import CHIP_PERIOD_S, Twin
from twin.sensors.magnetometer import SENSOR_A, SENSOR_B, THESIS_COEFFICIENTS, field_from_counts



@dataclass
class ChipTrace:
    """A chip's command and actual position (counts) and the ground truth, every sample."""

    time_s: list[float] = field(default_factory=list)
    command: list[int] = field(default_factory=list)
    actual: list[int] = field(default_factory=list)
    motor_command: list[int] = field(default_factory=list)
    truth_m: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in vars(self).items()}


def trace_chip(twin: Twin, chip: HCTL1100, truth=None, start_s: float | None = None) -> ChipTrace:
    """Record ``chip`` at every sample from now (``truth()`` gives a ground-truth scalar)."""
    trace = ChipTrace()
    t0 = twin.time_s if start_s is None else start_s

    def record(t: float) -> None:
        trace.time_s.append(t - t0)
        trace.command.append(chip.command)
        trace.actual.append(chip.actual_position)
        trace.motor_command.append(chip.motor_command)
        if truth is not None:
            trace.truth_m.append(float(truth()))

    # just after the chips' own sample at the same instant (scheduled later, so run later)
    twin.scheduler.every(CHIP_PERIOD_S, record, f"trace.{chip.name}", phase_s=twin.time_s)
    return trace


STEER_SETTLED_S = 0.2  # CHOSEN: the steering has settled once it holds this long
COUNTS_PER_WHEEL_DEGREE = 30  # 1440 counts x 7.5 / 360 (§6.3: one full step of the stepper = 1 degree of wheel)


def steer_to(twin: Twin, wheel_deg: float, timeout_s: float = 4.0) -> None:
    """Turn the wheels to ``wheel_deg`` (the shorter way) and wait until the steering chip has
    held its position (within 2 counts) for 0.2 s, judged at every chip sample."""
    target = round(((wheel_deg + 180.0) % 360.0 - 180.0) * COUNTS_PER_WHEEL_DEGREE)
    twin.steering.move_to(target)
    chip = twin.steer_chip
    since: list[float | None] = [None]

    def settled() -> bool:
        if abs(chip.command - chip.actual_position) > 2:
            since[0] = None
            return False
        if since[0] is None:
            since[0] = twin.time_s
        return twin.time_s - since[0] >= STEER_SETTLED_S

    twin.run_until(settled, timeout_s, poll_s=CHIP_PERIOD_S)


def steer_and_drive(host, direction_rad: float, velocity_reg: int, turn_limit_rad: float = math.radians(30)) -> None:
    """A behaviour's demand through the host's chips: the wheels turned to ``direction_rad`` the
    shorter way (steering chip, position mode); the drive at ``velocity_reg`` (integral velocity
    mode) once the wheels are within ``turn_limit_rad`` of it, stopped while they turn (CHOSEN:
    driving on while the wheels swing round curves the path). ``direction_rad`` is in the
    odometric frame: the chassis's estimated angle is taken off for the wheels' angle on it."""
    current = host.wheel_angle()
    turn = (direction_rad - host.odometry.theta_rad - current + math.pi) % (2 * math.pi) - math.pi
    host.steering.move_to(round(math.degrees(current + turn) * COUNTS_PER_WHEEL_DEGREE))
    host.drive.set_integral_velocity(velocity_reg if abs(turn) < turn_limit_rad else 0, acceleration_reg=16)


MAPPING_PERIOD_S = 0.25  # §7.3: the robot's EERUF period in the mapping runs
NO_ECHO_PATIENCE_ROUNDS = 8  # CHOSEN: rounds (2 s) before a sensor that never had a valid reading...
NO_ECHO_RANGE_M = 10.5  # ...reads what the module's range timer gives with no echo: its reach
# (§7.3, 10.5 m). CHOSEN: a miss off a specular surface is the usual cause (a wall inside the
# minimum range is the other: the runs that start near walls use the short mode for that);
# the mesh search's collisions and the bumpers cover a wrong "free".
CARRY_LIMIT_M = 0.25  # CHOSEN: a reading carried with the odometry further than this is dropped (the
# sensor then reads "no echo", as the module would): the first-order carry holds only while the
# beam still meets the same surface, and a reading carried across a cell of the map (30-40 cm)
# had gone negative where a sensor got no valid echo for metres (seen on the twin in short mode).


class LastValidRanges:
    """The sensor vector a mapping behaviour works from: each sensor's last valid reading,
    carried with the odometry since it was taken (r + (p_then - p_now) . u_k, to first order, as
    EERUF compensates motion): on the move EERUF rejects many readings, and an old reading
    taken elsewhere would otherwise stand for the present. A reading carried beyond
    CARRY_LIMIT_M, and a sensor with none yet after the patience, read NO_ECHO_RANGE_M rather
    than keeping the behaviour waiting for ever."""

    def __init__(self, sensors: int = 8):
        self.values: list[float | None] = [None] * sensors
        self.taken_at: list[tuple[float, float]] = [(0.0, 0.0)] * sensors
        self.rounds = 0

    def update(self, ranges: list[float | None], valid: list[bool], x_m: float = 0.0, y_m: float = 0.0,
               head_angle_rad: float = 0.0) -> list[float] | None:
        """Take a round's readings at the odometric (x, y); the vector, or None while still
        waiting for readings."""
        self.rounds += 1
        for k, (r, ok) in enumerate(zip(ranges, valid)):
            if r is not None and ok:
                self.values[k], self.taken_at[k] = r, (x_m, y_m)
        if any(v is None for v in self.values):
            if self.rounds < NO_ECHO_PATIENCE_ROUNDS:
                return None
            for k, v in enumerate(self.values):
                if v is None:
                    self.values[k], self.taken_at[k] = NO_ECHO_RANGE_M, (x_m, y_m)
        out = []
        for k, (v, (tx, ty)) in enumerate(zip(self.values, self.taken_at)):
            if math.hypot(tx - x_m, ty - y_m) > CARRY_LIMIT_M:
                self.values[k], self.taken_at[k] = v, (tx, ty) = NO_ECHO_RANGE_M, (x_m, y_m)
            a = head_angle_rad + 2 * math.pi * k / len(self.values)
            out.append(max(0.0, v + (tx - x_m) * math.cos(a) + (ty - y_m) * math.sin(a)))
        return out


class FieldReader:
    """The host reading the fluxgate magnetometer (§6.4.7, §7.4): a 40 ms count started on
    request, turned into the field (Oe) along the head's axes by the robot's own calibration (the
    thesis's coefficients, eq 7.8-7.11), then into the chassis frame by the head's angle at the
    request. ``latest`` is the last field read, or None before the first."""

    def __init__(self, twin: Twin):
        self._twin = twin
        self.latest: list[float] | None = None
        self._pending = False

    def request(self, head_angle_rad: float) -> None:
        if self._pending:
            return
        self._pending = True
        self._twin.read_magnetometer(lambda a, b: self._take(a, b, head_angle_rad))

    def _take(self, count_a: int, count_b: int, head_angle_rad: float) -> None:
        self._pending = False
        h_a = field_from_counts(count_a, SENSOR_A, THESIS_COEFFICIENTS["A"])
        h_b = field_from_counts(count_b, SENSOR_B, THESIS_COEFFICIENTS["B"])
        c, s = math.cos(head_angle_rad), math.sin(head_angle_rad)
        self.latest = [c * h_a - s * h_b, s * h_a + c * h_b]
