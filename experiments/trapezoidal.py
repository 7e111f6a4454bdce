"""§7.2c, Fig 7.4: Trapezoidal Profile mode, acceleration 1, maximum velocity 7, over 1.5 m,
with the drive in case 2 and in case 3. Recorded: velocity and position.

Figures: the peak of the measured velocity; the acceleration ripple (RMS over the ramp up of
the velocity error, measured minus profile, after removing its 0.25 s moving mean); the lag
(when the measured position reaches 0.75 m minus when the profile does); the final position
error a second after the profile ends.
"""

from __future__ import annotations

import numpy as np

from experiments.common import CHIP_PERIOD_S, trace_chip
from experiments.context import ExperimentContext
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
    twin.run_until(lambda: not twin.drive.read_status().profile_running, 60.0, poll_s=CHIP_PERIOD_S)
    twin.run_for(1.0)  # the final position error is read a second after the profile ends
    a = trace.arrays()
    return a["time_s"], (a["command"] - start) / e, (a["actual"] - start) / e


def metrics_of(t, profile, measured, distance_m) -> dict:
    v_profile = np.gradient(profile, t)
    v_measured = np.diff(measured, prepend=measured[0]) / CHIP_PERIOD_S
    vmax = v_profile.max()
    ramp = np.nonzero(v_profile < 0.99 * vmax)[0]
    ramp = ramp[ramp < np.argmax(v_profile >= 0.99 * vmax)] if (v_profile >= 0.99 * vmax).any() else ramp
    error = v_measured - v_profile
    window = max(1, round(MEAN_WINDOW_S / CHIP_PERIOD_S))
    ripple = error - moving_mean(error, window)
    half = 0.5 * distance_m
    lag = float(t[np.argmax(measured >= half)] - t[np.argmax(profile >= half)])
    return {"peak_velocity_m_s": float(moving_mean(v_measured, 8).max()),
            "profile_peak_velocity_m_s": float(vmax),
            "accel_ripple_m_s": float(np.sqrt(np.mean(ripple[ramp] ** 2))) if len(ramp) else 0.0,
            "lag_s": lag,
            "final_position_error_m": float(measured[-1] - distance_m)}


def run(context: ExperimentContext) -> dict:
    distance = DISTANCE_M  # even when quick: a shorter run never reaches velocity 7 at acceleration 1
    cases, traces = {}, {}
    for case in CASES:
        t, profile, measured = run_case(context, case, distance, MAX_VELOCITY_REG)
        cases[case] = metrics_of(t, profile, measured, distance)
        traces[case] = (t, profile, measured)
    _plot(context.out_dir / "trapezoidal.png", traces)
    return {"cases": cases, "distance_m": distance, "acceleration_reg": ACCELERATION_REG,
            "max_velocity_reg": MAX_VELOCITY_REG}


def _plot(path, traces) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(traces), figsize=(12, 6), sharex=True)
    for col, (case, (t, profile, measured)) in enumerate(traces.items()):
        v_measured = moving_mean(np.diff(measured, prepend=measured[0]) / CHIP_PERIOD_S, 8)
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
