"""The Ch 3 simulator: a point robot in a grown occupancy grid.

Drive (App A, eq 3.3): the wheel direction is set instantly; the forward force is
F = a V - b u with a = 2.4341 N/V and b = 59.247 N s/m as printed, mass 3 kg; the demand is an
angle and a power factor V/12. Between control intervals (0.5 s) the speed follows the exact
solution u(t) = u_inf + (u0 - u_inf) exp(-b t / m), u_inf = a V / b, and the position its
integral, checked for collision at half-cell steps: on a collision the robot stops at the last
free point and its velocity is zeroed.

A discrepancy kept visible (spec algorithms.md): the thesis says this motor and 5 cm wheel give
just above 20 cm/s at 12 V, but eq 3.3's constants give a terminal velocity of
2.4341 x 12 / 59.247 = 0.49 m/s with a time constant of 3 / 59.247 = 0.051 s. The printed
constants are the default; :class:`ForceModel` takes others.

Sensors: eight ranges (every 45 degrees from the robot's x axis) from the grown grid by ray
marching, with optional white noise; the odometric estimate is kept apart from the truth and
can be given an accumulating scale and heading error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from model.thesis import SONAR_COUNT
from simulator2d.environment import GridEnvironment

CONTROL_INTERVAL_S = 0.5  # §3.4: the controller samples every 0.5 s
SUPPLY_V = 12.0


@dataclass(frozen=True)
class ForceModel:
    """F = force_per_volt V - drag u (App A, eq 3.3), on a robot of ``mass_kg``."""

    force_per_volt_n_per_v: float = 2.4341  # eq 3.3 as printed
    drag_n_s_per_m: float = 59.247  # eq 3.3 as printed
    mass_kg: float = 3.0  # Ch 3's robot (the real one is 5 kg, §6.3)

    def terminal_velocity(self, volts: float) -> float:
        return self.force_per_volt_n_per_v * volts / self.drag_n_s_per_m

    @property
    def time_constant_s(self) -> float:
        return self.mass_kg / self.drag_n_s_per_m

    def advance(self, u0: float, volts: float, dt: float) -> tuple[float, float]:
        """Speed after ``dt`` and distance travelled over it (exact for a constant voltage)."""
        u_inf = self.terminal_velocity(volts)
        tau = self.time_constant_s
        decay = math.exp(-dt / tau)
        u1 = u_inf + (u0 - u_inf) * decay
        distance = u_inf * dt + (u0 - u_inf) * tau * (1.0 - decay)
        return u1, distance


@dataclass(frozen=True)
class OdometryError:
    """Accumulating odometric error (default none): a scale error on distance and a heading
    drift per metre travelled."""

    scale: float = 0.0
    heading_drift_rad_per_m: float = 0.0


@dataclass
class Demand:
    """An actuator demand: the wheels' direction (rad) and a power factor in [-1, 1] (V / 12)."""

    direction_rad: float
    power: float


@dataclass
class Reading:
    time_s: float
    ranges_m: list[float]
    x_m: float  # the odometric estimate
    y_m: float
    collided: bool


@dataclass
class Simulator2D:
    env: GridEnvironment
    start_xy: tuple[float, float]
    force: ForceModel = field(default_factory=ForceModel)
    odometry_error: OdometryError = field(default_factory=OdometryError)
    range_noise_m: float = 0.0
    max_range_m: float = 10.0
    seed: int = 0

    def __post_init__(self) -> None:
        x, y = self.start_xy
        if self.env.blocked(x, y):
            raise ValueError(f"the start ({x:.2f}, {y:.2f}) m is inside an object (or within the robot's radius of "
                             f"one) or outside the map")
        self.rng = np.random.default_rng(self.seed)
        self.x, self.y = float(x), float(y)
        self.speed = 0.0
        self.time_s = 0.0
        self.est_x, self.est_y = float(x), float(y)
        self._heading_error = 0.0
        self.collisions = 0
        self.path = [(self.x, self.y)]

    # ------------------------------------------------------------------ sensing

    def ranges(self) -> list[float]:
        """Eight ranges from the robot (a point in the grown map) to the grown objects."""
        out = []
        step = self.env.fine_m / 2
        for k in range(SONAR_COUNT):
            a = k * 2 * math.pi / SONAR_COUNT
            dx, dy = math.cos(a), math.sin(a)
            r = 0.0
            while r < self.max_range_m and not self.env.blocked(self.x + r * dx, self.y + r * dy):
                r += step
            if self.range_noise_m > 0:
                r += float(self.rng.normal(0.0, self.range_noise_m))
            out.append(max(0.0, min(r, self.max_range_m)))
        return out

    def sense(self, collided: bool = False) -> Reading:
        return Reading(self.time_s, self.ranges(), self.est_x - self.start_xy[0], self.est_y - self.start_xy[1],
                       collided)

    # ------------------------------------------------------------------- acting

    def act(self, demand: Demand, interval_s: float = CONTROL_INTERVAL_S) -> Reading:
        """Apply a demand for one control interval and sense at its end."""
        power = max(-1.0, min(1.0, demand.power))
        u1, distance = self.force.advance(self.speed, power * SUPPLY_V, interval_s)
        dx, dy = math.cos(demand.direction_rad), math.sin(demand.direction_rad)
        step = self.env.cell_m / 2
        travelled = 0.0
        collided = False
        direction = 1.0 if distance >= 0 else -1.0
        while travelled < abs(distance):
            d = min(step, abs(distance) - travelled)
            nx, ny = self.x + direction * d * dx, self.y + direction * d * dy
            if self.env.blocked(nx, ny):
                collided = True
                break
            self.x, self.y = nx, ny
            travelled += d
        if collided:
            u1 = 0.0  # Ch 3: velocity zeroed on collision
            self.collisions += 1
        self.speed = u1
        e = self.odometry_error
        moved = direction * travelled
        self._heading_error += e.heading_drift_rad_per_m * abs(moved)
        est_a = demand.direction_rad + self._heading_error
        self.est_x += moved * (1.0 + e.scale) * math.cos(est_a)
        self.est_y += moved * (1.0 + e.scale) * math.sin(est_a)
        self.time_s += interval_s
        self.path.append((self.x, self.y))
        return self.sense(collided)
