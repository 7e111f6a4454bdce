"""Behaviours fused by vector addition (§3.6.1, §5.4, §8.3, spec algorithms.md): wander, avoid
and coverage, weighted by their gains and summed into a drive demand (a wheel direction and a
power factor, or on the robot the controllers' set points)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from model.thesis import SONAR_COUNT

WANDER_MAX_DEVIATION_RAD = math.radians(36.0)  # §3.6.1: +/-36 degrees
MIN_RANGE_M = 0.05  # CHOSEN: avoid's repulsion is capped at this range (no infinite vectors)
SENSOR_ANGLES = tuple(2 * math.pi * k / SONAR_COUNT for k in range(SONAR_COUNT))


@dataclass(frozen=True)
class Gains:
    wander: float = 1.0  # K1
    avoid: float = 0.3  # K2
    coverage: float = 0.0


@dataclass
class DriveDemand:
    direction_rad: float
    power: float  # 0..1 of full speed


def wander(direction_rad: float, rng: np.random.Generator) -> np.ndarray:
    """A unit vector deviating from the present direction by a random angle within +/-36 degrees."""
    a = direction_rad + rng.uniform(-WANDER_MAX_DEVIATION_RAD, WANDER_MAX_DEVIATION_RAD)
    return np.array([math.cos(a), math.sin(a)])


def avoid(ranges_m: list[float | None], valid: list[bool] | None = None, head_angle_rad: float = 0.0) -> np.ndarray:
    """Sum over sensors of a repulsion inversely proportional to the range, pointing away from
    the direction the sensor faces (invalid or missing readings repel nothing)."""
    total = np.zeros(2)
    for k, r in enumerate(ranges_m):
        if r is None or (valid is not None and not valid[k]):
            continue
        a = head_angle_rad + SENSOR_ANGLES[k]
        total -= np.array([math.cos(a), math.sin(a)]) / max(r, MIN_RANGE_M)
    return total


def fuse(wander_v: np.ndarray, avoid_v: np.ndarray, coverage_v: np.ndarray, gains: Gains,
         max_power: float = 1.0) -> DriveDemand:
    """The weighted sum of the behaviours' vectors as a demand (power saturates at max_power)."""
    v = gains.wander * wander_v + gains.avoid * avoid_v + gains.coverage * coverage_v
    norm = float(np.hypot(*v))
    if norm < 1e-12:
        return DriveDemand(0.0, 0.0)
    return DriveDemand(math.atan2(v[1], v[0]), min(max_power, norm))
