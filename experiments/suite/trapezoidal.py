"""§7.2c, Fig 7.4: Trapezoidal Profile mode, acceleration 1, maximum velocity 7, over 1.5 m,
with the drive in case 2 and in case 3. Recorded: velocity and position.

Figures: the peak of the measured velocity; the acceleration ripple (RMS over the ramp up of
the velocity error, measured minus profile, after removing its 0.25 s moving mean); the lag
(when the measured position reaches 0.75 m minus when the profile does); the final position
error a second after the profile ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from experiments.common import trace_chip
from experiments.context import ExperimentContext
from experiments.registry import SUITE
from twin.runtime import TwinConfig

DISTANCE_M = 1.5  # §7.2c
ACCELERATION_REG = 1  # §7.2c: "acceleration 1" = 1/256 count per sample^2 (controllers/README.md)
MAX_VELOCITY_REG = 7  # §7.2c: the largest at which the drive can operate
CASES = ("2", "3")
MEAN_WINDOW_S = 0.25


def moving_mean(x: np.ndarray, samples: int) -> np.ndarray:
    kernel = np.ones(samples) / samples
    return np.convolve(x, kernel, mode="same")


def run_case(context: ExperimentContext, case: str, distance_m: float, max_velocity: int):
    twin = context.make_twin(TwinConfig(arena="open", floor="tile", seed=context.seed, drive_case=case), f"case{case}")
    twin.run_for(0.2)
    e = twin.params.odometry.counts_per_m
    start = twin.drive.read_position()
    trace = trace_chip(twin, twin.drive_chip)
    twin.drive.trapezoidal_move(start + round(distance_m * e), ACCELERATION_REG, max_velocity)
    twin.run_until(lambda: not twin.drive.read_status().profile_running, 60.0, poll_s=twin.chip_period_s)
    twin.run_for(1.0)  # the final position error is read a second after the profile ends
    a = trace.arrays()
    return a["time_s"], (a["command"] - start) / e, (a["actual"] - start) / e


@dataclass
class TrapezoidCase:
    peak_velocity_m_s: float
    profile_peak_velocity_m_s: float
    accel_ripple_m_s: float
    lag_s: float
    final_position_error_m: float


@dataclass
class TrapezoidalResult:
    cases: dict[str, TrapezoidCase]
    distance_m: float
    acceleration_reg: int
    max_velocity_reg: int


def metrics_of(t, profile, measured, distance_m, period_s: float) -> TrapezoidCase:
    """The figures of one case; ``period_s`` is the chips' sample period (the trace's spacing)."""
    v_profile = np.gradient(profile, t)
    v_measured = np.diff(measured, prepend=measured[0]) / period_s
    vmax = v_profile.max()
    ramp = np.nonzero(v_profile < 0.99 * vmax)[0]
    ramp = ramp[ramp < np.argmax(v_profile >= 0.99 * vmax)] if (v_profile >= 0.99 * vmax).any() else ramp
    error = v_measured - v_profile
    window = max(1, round(MEAN_WINDOW_S / period_s))
    ripple = error - moving_mean(error, window)
    half = 0.5 * distance_m
    lag = float(t[np.argmax(measured >= half)] - t[np.argmax(profile >= half)])
    return TrapezoidCase(float(moving_mean(v_measured, 8).max()), float(vmax),
                         float(np.sqrt(np.mean(ripple[ramp] ** 2))) if len(ramp) else 0.0, lag,
                         float(measured[-1] - distance_m))


def section(r: TrapezoidalResult) -> list[str]:
    rows = ["| case | peak velocity | profile peak | accel ripple (RMS) | lag at 0.75 m | final error |",
            "| --- | --- | --- | --- | --- | --- |"]
    for case, v in r.cases.items():
        rows.append(f"| {case} | {v.peak_velocity_m_s:.3f} m/s | {v.profile_peak_velocity_m_s:.3f} m/s | "
                    f"{v.accel_ripple_m_s:.3f} m/s | {v.lag_s:.2f} s | {1000 * v.final_position_error_m:.1f} mm |")
    register_speed = max(v.profile_peak_velocity_m_s for v in r.cases.values())
    return rows + ["", f"Register velocity {r.max_velocity_reg} is {register_speed:.3f} m/s; the calibrated drive's top "
                   "speed at 12 V is 0.30 m/s (§7.2), so the twin saturates during the cruise and lags the profile, "
                   "case 3 (lower gain) more than case 2. The thesis calls 7 'the largest at which the drive can "
                   "operate'.", "", "![trapezoidal](trapezoidal/trapezoidal.png)"]


# the whole 1.5 m even when quick: a shorter run never reaches velocity 7 at acceleration 1
@SUITE.add("trapezoidal", chapter=7, place="7.2c", title="§7.2c Trapezoidal profile (Fig 7.4)",
           summary="§7.2c Fig 7.4: trapezoidal profile, acceleration 1, maximum velocity 7, 1.5 m",
           full={"distance_m": DISTANCE_M}, quick={"distance_m": DISTANCE_M}, report=section)
def run(context: ExperimentContext, distance_m: float) -> TrapezoidalResult:
    distance = distance_m
    cases, traces = {}, {}
    period = context.params.controller.chip_period_s
    for case in CASES:
        t, profile, measured = run_case(context, case, distance, MAX_VELOCITY_REG)
        cases[case] = metrics_of(t, profile, measured, distance, period)
        traces[case] = (t, profile, measured)
    _plot(context.out_dir / "trapezoidal.png", traces, period)
    return TrapezoidalResult(cases, distance, ACCELERATION_REG, MAX_VELOCITY_REG)


def _plot(path, traces, period_s: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(traces), figsize=(12, 6), sharex=True)
    for col, (case, (t, profile, measured)) in enumerate(traces.items()):
        v_measured = moving_mean(np.diff(measured, prepend=measured[0]) / period_s, 8)
        axes[0, col].plot(t, 100 * np.gradient(profile, t), "--", label="profile")
        axes[0, col].plot(t, 100 * v_measured, label="twin (odometry)")
        axes[0, col].set_ylabel("velocity (cm/s)")
        axes[0, col].set_title(f"case {case}")
        axes[1, col].plot(t, profile, "--", label="profile")
        axes[1, col].plot(t, measured, label="twin (odometry)")
        axes[1, col].set_ylabel("position (m)")
        axes[1, col].set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Trapezoidal profile, acceleration 1, maximum velocity 7 (compare Fig 7.4)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
