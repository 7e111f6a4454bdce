"""The sensor vector a behaviour works from, and the magnetometer read by the host (§6.4.7, §7.3, §7.4)."""

from __future__ import annotations

import math

from model.thesis import SONAR_COUNT, SONAR_REACH_M, linearised_field_oe

NO_ECHO_PATIENCE_ROUNDS = 8  # CHOSEN: rounds (2 s) before a sensor that never had a valid reading...
NO_ECHO_RANGE_M = SONAR_REACH_M  # ...reads what the module's range timer gives with no echo: its reach
# (§7.3, 10.5 m). CHOSEN: a miss off a specular surface is the usual cause (a wall inside the
# minimum range is the other: the runs that start near walls use the short mode for that). The
# value is flagged as no echo (LastValidRanges.echoed): the map's coverage does not read it as
# free space (navigation/coverage.py); the mesh search's collisions and the bumpers cover a wrong "free".
CARRY_LIMIT_M = 0.25  # CHOSEN: a reading carried with the odometry further than this is dropped (the
# sensor then reads "no echo", as the module would): the first-order carry holds only while the
# beam still meets the same surface, and a reading carried across a cell of the map (30-40 cm)
# had gone negative where a sensor got no valid echo for metres (seen on the twin in short mode).


class LastValidRanges:
    """The sensor vector a mapping behaviour works from: each sensor's last valid reading,
    carried with the odometry since it was taken (r + (p_then - p_now) . u_k, to first order, as
    EERUF compensates motion): on the move EERUF rejects many readings, and an old reading
    taken elsewhere would otherwise stand for the present. A reading carried beyond
    CARRY_LIMIT_M, and a sensor with none yet after the patience, read the sonar's reach rather
    than keeping the behaviour waiting for ever; ``echoed`` says which values stand on an echo
    (the host tells the two apart by the range timer's no-echo interrupt, §7.3)."""

    def __init__(self, sensors: int = SONAR_COUNT, reach_m: float = NO_ECHO_RANGE_M):
        self.values: list[float | None] = [None] * sensors
        self.taken_at: list[tuple[float, float]] = [(0.0, 0.0)] * sensors
        self.rounds = 0
        self.reach_m = reach_m
        self.echoed: list[bool] = [False] * sensors

    def update(self, ranges: list[float | None], valid: list[bool], x_m: float = 0.0, y_m: float = 0.0,
               head_angle_rad: float = 0.0) -> list[float] | None:
        """Take a round's readings at the odometric (x, y); the vector, or None while still
        waiting for readings."""
        self.rounds += 1
        for k, (r, ok) in enumerate(zip(ranges, valid)):
            if r is not None and ok:
                self.values[k], self.taken_at[k], self.echoed[k] = r, (x_m, y_m), True
        if any(v is None for v in self.values):
            if self.rounds < NO_ECHO_PATIENCE_ROUNDS:
                return None
            for k, v in enumerate(self.values):
                if v is None:
                    self.values[k], self.taken_at[k], self.echoed[k] = self.reach_m, (x_m, y_m), False
        out = []
        for k, (v, (tx, ty)) in enumerate(zip(self.values, self.taken_at)):
            if math.hypot(tx - x_m, ty - y_m) > CARRY_LIMIT_M:
                self.values[k], self.taken_at[k] = v, (tx, ty) = self.reach_m, (x_m, y_m)
                self.echoed[k] = False
            a = head_angle_rad + 2 * math.pi * k / len(self.values)
            out.append(max(0.0, v + (tx - x_m) * math.cos(a) + (ty - y_m) * math.sin(a)))
        return out


class FieldReader:
    """The host reading the fluxgate magnetometer (§6.4.7, §7.4): a 40 ms count started on
    request, turned into the field (Oe) along the head's axes by the robot's own calibration (the
    thesis's coefficients, eq 7.8-7.11), then into the chassis frame by the head's angle at the
    request. ``latest`` is the last field read, or None before the first."""

    def __init__(self, robot):
        self._robot = robot
        self.latest: list[float] | None = None
        self._pending = False

    def request(self, head_angle_rad: float) -> None:
        if self._pending:
            return
        self._pending = True
        self._robot.read_magnetometer(lambda a, b: self._take(a, b, head_angle_rad))

    def _take(self, count_a: int, count_b: int, head_angle_rad: float) -> None:
        self._pending = False
        h_a, h_b = linearised_field_oe(count_a, "A"), linearised_field_oe(count_b, "B")
        c, s = math.cos(head_angle_rad), math.sin(head_angle_rad)
        self.latest = [c * h_a - s * h_b, s * h_a + c * h_b]
