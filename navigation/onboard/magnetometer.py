"""The magnetometer's calibration, the robot's own procedure (§7.4, eq 7.8-7.11, sensors.md).

With the stepper off, readings every 0.75 degrees over the head's 315 degrees give each
sensor's maximum and minimum counts; its zero-field count T0 is what it reads when the other
sensor sees the whole field (at the other's extremes). The linearisation
H = c0 + c1 (T/T0 - 1) + c2 ((T - Tmin)/T0)^2 is then fixed by H(T0) = 0, H(Tmax) = +0.5 Oe
and H(Tmin) = -0.5 Oe: three linear equations in (c0, c1, c2). The counts are first averaged
over one cycle of the head stepper's four states, whose magnets disturb each reading.
"""

from __future__ import annotations

import numpy as np

EARTH_FIELD_OE = 0.5  # the magnitude the calibration assigns to the extremes (§7.4)


def solve_coefficients(t0: float, tmax: float, tmin: float, field_oe: float = EARTH_FIELD_OE) -> tuple[float, float, float]:
    """(c0, c1, c2) with H(T0) = 0, H(Tmax) = +field, H(Tmin) = -field."""
    rows = [[1.0, t / t0 - 1.0, ((t - tmin) / t0) ** 2] for t in (t0, tmax, tmin)]
    c = np.linalg.solve(np.array(rows), np.array([0.0, field_oe, -field_oe]))
    return float(c[0]), float(c[1]), float(c[2])


EDGE_READINGS = 6  # an extreme this close to either end of the sweep may lie beyond it


STEPPER_CYCLE_STEPS = 4  # the head stepper's four electrical states (§7.4)


def _cycle_mean(counts: np.ndarray) -> np.ndarray:
    """Moving mean over one stepper cycle (valid part only)."""
    k = np.ones(STEPPER_CYCLE_STEPS) / STEPPER_CYCLE_STEPS
    return np.convolve(counts, k, mode="valid")


def _interior_extremes(counts: np.ndarray) -> list[int]:
    """Indices of the maximum and minimum that lie inside the sweep, not at its ends."""
    n = len(counts)
    return [i for i in (int(np.argmax(counts)), int(np.argmin(counts))) if EDGE_READINGS <= i < n - EDGE_READINGS]


def sweep_figures(counts_a: np.ndarray, counts_b: np.ndarray) -> dict[str, dict[str, float]]:
    """T0, Tmax, Tmin of each sensor from a head sweep (see the module docstring). The 315-degree
    sweep can miss one extreme of a sensor: only extremes inside the sweep are used for T0."""
    # one stepper cycle (four steps) averaged out, so that no extreme is set by one phase state
    counts_a, counts_b = (_cycle_mean(c) for c in (np.asarray(counts_a, float), np.asarray(counts_b, float)))
    out = {}
    for name, own, other in (("A", counts_a, counts_b), ("B", counts_b, counts_a)):
        where = _interior_extremes(other)
        if not where:
            raise ValueError(f"the sweep holds neither extreme of sensor {'B' if name == 'A' else 'A'} inside it")
        t0 = float(np.mean([own[i] for i in where]))
        out[name] = {"T0": t0, "Tmax": float(own.max()), "Tmin": float(own.min())}
    return out
