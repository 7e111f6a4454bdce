"""The two fluxgate sensors on the head's bridge, read by counting pulses (§6.4.7, §7.4).

The field at the sensors is the Earth's (0.5 Oe, horizontal, the arena's direction), plus a
slowly varying distortion of the lab over the floor, plus the head stepper's permanent magnets
in the rotor's four electrical states. Each sensor's pulse frequency depends on the field
along its axis, non-linearly; the counts are those pulses over the 0.04 s window gated by
timer 0 (an integer, with the pulse train's random phase at the window's start).

The count law is CHOSEN as the exact inverse of the thesis's own fitted linearisation
(§7.4, eq 7.8-7.11, coefficients below): the real sensors behaved as that law says, through
T0 at zero field, Tmax at +0.5 Oe and Tmin at -0.5 Oe, "roughly sinusoidal, sharper at the
peaks" over a head sweep. Calibration (the robot's own procedure, navigation/onboard/magnetometer.py)
then recovers the field up to the stepper's undulation and the lab's distortion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from model.checks import finite_number
from model.thesis import MAGNETOMETER_COEFFICIENTS, MAGNETOMETER_COUNTS, linearised_field_oe


@dataclass(frozen=True)
class FluxgateSensor:
    name: str
    zero_field_counts: float  # T0
    max_counts: float  # Tmax, at +0.5 Oe
    min_counts: float  # Tmin, at -0.5 Oe
    axis_deg: float  # direction of its axis in the head frame

    def counts(self, field_oe: float) -> float:
        """Counts in the window for a field along the axis: the root near T0 of
        H = c0 + c1 (T/T0 - 1) + c2 ((T - Tmin)/T0)^2 with the thesis's coefficients."""
        c0, c1, c2 = THESIS_COEFFICIENTS[self.name]
        m = self.min_counts / self.zero_field_counts
        a, b, c = c2, c1 - 2.0 * c2 * m, c0 - c1 + c2 * m * m - field_oe
        u = (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a) if a else -c / b
        alt = (-b - math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a) if a else u
        if abs(alt - 1.0) < abs(u - 1.0):
            u = alt
        return u * self.zero_field_counts


THESIS_COEFFICIENTS = MAGNETOMETER_COEFFICIENTS  # §7.4 eq 7.8-7.11 (model/thesis.py)
SENSOR_A = FluxgateSensor("A", *(float(MAGNETOMETER_COUNTS["A"][k]) for k in ("T0", "Tmax", "Tmin")), 0.0)  # §7.4
SENSOR_B = FluxgateSensor("B", *(float(MAGNETOMETER_COUNTS["B"][k]) for k in ("T0", "Tmax", "Tmin")), 90.0)  # at right angles


def field_from_counts(counts: float, sensor: FluxgateSensor, coefficients: tuple[float, float, float]) -> float:
    """The robot's estimate of the field along a sensor's axis (Oe) from its counts (eq 7.8)."""
    return linearised_field_oe(counts, sensor.name, coefficients)


@dataclass(frozen=True)
class MagnetometerParams:
    window_s: float = 0.04  # §6.4.7
    # CHOSEN: the head stepper's rotor magnets, seen at the bridge: 0.008 Oe (+/-0.9 degrees of
    # a 0.5 Oe field), pointing a different way in each of the four electrical states: the
    # four-step undulation of §7.4. Calibration target: the +/-2 degrees after calibration.
    stepper_field_oe: float = 0.008
    stepper_field_angles_deg: tuple[float, float, float, float] = (0.0, 90.0, 180.0, 270.0)
    # CHOSEN: lab distortion, a smooth field over the floor: 0.02 Oe over a 3 m wavelength.
    distortion_oe: float = 0.02
    distortion_wavelength_m: float = 3.0

    def __post_init__(self) -> None:
        for name in ("window_s", "distortion_wavelength_m"):
            value = getattr(self, name)
            if not finite_number(value) or value <= 0:
                raise ValueError(f"MagnetometerParams.{name} must be a positive number, got {value!r}")
        for name in ("stepper_field_oe", "distortion_oe"):
            value = getattr(self, name)
            if not finite_number(value):
                raise ValueError(f"MagnetometerParams.{name} must be a finite number, got {value!r}")


class Magnetometer:
    def __init__(self, earth_field_oe: tuple[float, float], params: MagnetometerParams = MagnetometerParams(),
                 seed: int = 0):
        self.params = params
        self.earth = np.asarray(earth_field_oe, dtype=float)
        self._earth_x, self._earth_y = float(self.earth[0]), float(self.earth[1])
        self.rng = np.random.default_rng(seed)
        phase_rng = np.random.default_rng(seed + 7919)
        self._phases = phase_rng.uniform(0, 2 * math.pi, size=4)
        self.sensors = (SENSOR_A, SENSOR_B)

    def lab_field(self, x: float, y: float) -> np.ndarray:
        """The world's horizontal field (Oe) at a floor position: Earth plus the lab's distortion."""
        return np.array(self._lab_field_xy(x, y))

    def _lab_field_xy(self, x: float, y: float) -> tuple[float, float]:
        """:meth:`lab_field` as two numbers (the field is read every magnetometer window: no
        arrays on the way)."""
        p = self.params
        k = 2 * math.pi / p.distortion_wavelength_m
        a, b, c, d = self._phases
        dx = p.distortion_oe * math.sin(k * x + a) * math.cos(k * y + b)
        dy = p.distortion_oe * math.cos(k * x + c) * math.sin(k * y + d)
        return self._earth_x + dx, self._earth_y + dy

    def field_in_head(self, x: float, y: float, head_world_angle: float, stepper_state: int) -> np.ndarray:
        """The field along the head's x and y axes at the sensors."""
        w0, w1 = self._lab_field_xy(x, y)
        c, s = math.cos(head_world_angle), math.sin(head_world_angle)
        angle = math.radians(self.params.stepper_field_angles_deg[stepper_state % 4])
        f = self.params.stepper_field_oe
        return np.array([(c * w0 + s * w1) + f * math.cos(angle), (-s * w0 + c * w1) + f * math.sin(angle)])

    def stepper_angle_error_rad(self, x: float, y: float, head_world_angle: float, stepper_state: int) -> float:
        """How far the head stepper's magnets in ``stepper_state`` turn the field direction the
        sensors see (rad, in the head frame): the angle of :meth:`field_in_head` less the lab
        field's own angle there (§7.4's four-step undulation, before any counting)."""
        w0, w1 = self._lab_field_xy(x, y)
        c, s = math.cos(head_world_angle), math.sin(head_world_angle)
        seen = self.field_in_head(x, y, head_world_angle, stepper_state)
        turned = math.atan2(seen[1], seen[0]) - math.atan2(-s * w0 + c * w1, c * w0 + s * w1)
        return (turned + math.pi) % (2 * math.pi) - math.pi

    def counts(self, field_head: np.ndarray) -> tuple[int, int]:
        """Pulses counted over the window by counters 1 and 2 (start value minus read value)."""
        out = []
        for sensor in self.sensors:
            a = math.radians(sensor.axis_deg)
            along = field_head[0] * math.cos(a) + field_head[1] * math.sin(a)
            expected = sensor.counts(along)
            out.append(int(math.floor(expected + self.rng.uniform(0.0, 1.0))))
        return out[0], out[1]
