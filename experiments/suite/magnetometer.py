"""§7.4, Fig 7.9-7.11: magnetometer calibration. The head is homed to its limit, then stepped
through its 315 degrees, 0.75 degrees a step, the stepper switched off for each reading;
counts of sensors A and B against head angle; the robot's own calibration
(navigation/onboard/magnetometer.py); the calibrated field and the angle error against head angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigation.onboard.magnetometer import solve_coefficients, sweep_figures
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.registry import SUITE
from model.thesis import MAGNETOMETER_ANGLE_ERROR_DEG, MAGNETOMETER_COEFFICIENTS, MAGNETOMETER_COUNTS
from twin.runtime import TwinConfig

PLACEMENT_YAW_DEG = 45.0
STEP_RATE_S = 0.01
SETTLE_S = 0.03  # after each step, before the stepper is switched off
OFF_SETTLE_S = 0.01


@dataclass
class SensorCounts:
    """A sensor's counts as the robot's calibration found them in the sweep."""

    T0: float
    Tmax: float
    Tmin: float


@dataclass
class MagnetometerResult:
    counts: dict[str, SensorCounts]
    coefficients: dict[str, tuple[float, float, float]]
    max_abs_angle_error_deg: float
    readings: int


def _field(counts: np.ndarray, figures: SensorCounts, coefficients) -> np.ndarray:
    """eq 7.8 with the sweep's own T0 and Tmin (the robot calibrating itself)."""
    c0, c1, c2 = coefficients
    return c0 + c1 * (counts / figures.T0 - 1.0) + c2 * ((counts - figures.Tmin) / figures.T0) ** 2


def section(r: MagnetometerResult) -> list[str]:
    rows = ["| sensor | figure | thesis | twin |", "| --- | --- | --- | --- |"]
    for sensor in ("A", "B"):
        for key in ("T0", "Tmax", "Tmin"):
            rows.append(f"| {sensor} | {key} | {MAGNETOMETER_COUNTS[sensor][key]} | {getattr(r.counts[sensor], key):.1f} |")
        thesis, c = MAGNETOMETER_COEFFICIENTS[sensor], r.coefficients[sensor]
        rows.append(f"| {sensor} | c0, c1, c2 | {thesis[0]:.5f}, {thesis[1]:.4f}, {thesis[2]:.4f} "
                    f"| {c[0]:.5f}, {c[1]:.4f}, {c[2]:.4f} |")
    rows.append(f"| - | max angle error | +/-{MAGNETOMETER_ANGLE_ERROR_DEG:g} degrees | "
                f"{r.max_abs_angle_error_deg:.2f} degrees |")
    return rows + ["", "A calibration target: the counts are those of the thesis's sensors by construction (the count law "
                   "is the inverse of its fitted law); the robot's own calibration procedure on the twin's sweep then "
                   "recovers coefficients close to the thesis's, and the angle error shows the four-step undulation of "
                   "the head stepper's magnets.", "", "![magnetometer](magnetometer/magnetometer.png)"]


# the whole range even when quick: the calibration needs all four extremes (3 s of wall time)
def _magnetometer(g) -> str:
    counts = [abs(g(f"counts.{s}.{k}") / MAGNETOMETER_COUNTS[s][k] - 1) for s in ("A", "B") for k in ("T0", "Tmax", "Tmin")]
    return f"within {100 * max(counts):.1f}% each; {g('max_abs_angle_error_deg'):.2f} degrees"


COMPARISONS = (
    Comparison("7.4 magnetometer (target)", f"T0, Tmax, Tmin of A and B (§7.4); +/-{MAGNETOMETER_ANGLE_ERROR_DEG:g} degrees",
               _magnetometer),
)


@SUITE.add("magnetometer", chapter=7, place="7.4", title="§7.4 Magnetometer calibration (Fig 7.9-7.11)",
           summary="§7.4 Fig 7.9-7.11: head sweep, counts, the robot's calibration, angle error", report=section,
           comparisons=COMPARISONS)
def run(context: ExperimentContext) -> MagnetometerResult:
    result, plotted = _sweep_and_calibrate(context)
    _plot(context.out_dir, *plotted)
    return result


def calibrate_from_head_sweep(context: ExperimentContext) -> MagnetometerResult:
    """One head sweep on a twin made through ``context`` and the robot's own calibration of its
    counts (§7.4): each sensor's T0, Tmax and Tmin, the coefficients solved from them, the
    largest angle error after calibration. Calibration checks its targets with it
    (calibration/targets.py); nothing is written."""
    return _sweep_and_calibrate(context)[0]


def _sweep_and_calibrate(context: ExperimentContext) -> tuple[MagnetometerResult, tuple]:
    """The result and what its plot draws (head angles, both sensors' counts and fields, the error)."""
    # The head sweeps 315 degrees: the robot is placed turned 45 degrees to the field, so the 45
    # degrees the head cannot reach fall between the four extremes the calibration needs.
    twin = context.make_twin(TwinConfig(arena="open", floor="tile",
                                        start_pose=(0.0, 0.0, math.radians(PLACEMENT_YAW_DEG))), "magnetometer")
    head = twin.hardware.head
    # home the head to its limit (the infrared pair at the end of its travel)
    while not twin.hardware.head.at_limit():
        head.step(-1)
        twin.run_for(STEP_RATE_S)
        if head.step_index < -300:
            raise RuntimeError("the head never reached its limit sensor")
    head.step_index = 0  # the software's zero: the limit
    steps = round(twin.params.head.range_deg / twin.params.head_degrees_per_step())
    progress = context.progress_bar("magnetometer", steps * 0.08 + twin.time_s)
    angles, counts_a, counts_b, true_phi = [], [], [], []
    lower = -math.radians(twin.params.head.range_deg) / 2
    for k in range(steps):
        if k:
            head.step(+1)
        twin.run_for(SETTLE_S)
        head.release()  # "stepper off while reading" (§7.4)
        twin.run_for(OFF_SETTLE_S)
        got = []
        twin.hardware.read_magnetometer(lambda a, b: got.append((a, b)))
        twin.run_for(0.041)
        a, b = got[0]
        counts_a.append(a)
        counts_b.append(b)
        angles.append(lower + math.radians(twin.params.head_degrees_per_step()) * head.step_index)
        x, y = twin.experimenter.truth.xy
        world = twin.experimenter.field_at(x, y)
        true_phi.append(math.atan2(world[1], world[0]) - twin.experimenter.truth.head_world_angle)
        head.energise()
        progress(twin.time_s)
    progress.done()
    counts_a, counts_b = np.array(counts_a, dtype=float), np.array(counts_b, dtype=float)
    figures = {name: SensorCounts(**f) for name, f in sweep_figures(counts_a, counts_b).items()}
    coefficients = {name: solve_coefficients(f.T0, f.Tmax, f.Tmin) for name, f in figures.items()}
    ha = _field(counts_a, figures["A"], coefficients["A"])
    hb = _field(counts_b, figures["B"], coefficients["B"])
    alpha = np.arctan2(-ha, hb)  # §7.4: alpha = atan(-H_a / H_b); the field is alpha + 90 degrees from the head's x
    error = np.degrees((alpha + math.pi / 2 - np.array(true_phi) + math.pi) % (2 * math.pi) - math.pi)
    error -= np.mean(error)  # the angle is relative (the calibration has no absolute reference)
    return (MagnetometerResult(figures, coefficients, float(np.abs(error).max()), len(angles)),
            (np.degrees(angles), counts_a, counts_b, ha, hb, error))


def _plot(out_dir, angles, counts_a, counts_b, ha, hb, error) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    axes[0].plot(angles, counts_a, label="sensor A")
    axes[0].plot(angles, counts_b, label="sensor B")
    axes[0].set_ylabel("counts in 0.04 s")
    axes[0].set_title("raw counts (compare Fig 7.9)")
    axes[1].plot(angles, ha, label="H_a")
    axes[1].plot(angles, hb, label="H_b")
    axes[1].set_ylabel("field (Oe)")
    axes[1].set_title("calibrated field (compare Fig 7.10)")
    axes[2].plot(angles, error)
    axes[2].set_ylabel("angle error (degrees)")
    axes[2].set_title("angle error (compare Fig 7.11)")
    for ax in axes:
        ax.set_xlabel("head angle (degrees)")
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "magnetometer.png", dpi=110)
    plt.close(fig)
