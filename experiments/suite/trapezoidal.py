"""§7.2c, Fig 7.4: Trapezoidal Profile mode, acceleration 1, maximum velocity 7, over 1.5 m,
with the drive in case 2 and in case 3. Recorded: velocity and position.

The chip's profile climbs in velocity steps: its command position advances by whole counts, so
at acceleration 1 (1/256 count per sample squared) the commanded velocity rises by one count per
sample every 256 samples (0.52 s). What the test can tell the cases by (issue 16):

* the acceleration through each of the profile's velocity steps (the robot's mean acceleration
  while the profile's velocity is between k and k + 1 counts per sample), against the profile's;
* the following error on the ramp (command minus actual position, mean over the middle half of
  the ramp): a type-1 loop follows a ramp with an error of velocity over its velocity constant,
  so the lower gain (case 3) lags in proportion;
* the start delay (the profile must lead by the gearbox friction's dead band before the motor
  breaks the robot free: case 3's is three times case 2's);
* the peak of the measured velocity, the acceleration ripple (RMS over the ramp of the velocity
  error after removing its 0.25 s moving mean), the lag at half way and the final position
  error a second after the profile ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from experiments.common import trace_chip
from experiments.context import ExperimentContext
from experiments.figures import Comparison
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
    twin = context.make_twin(TwinConfig(arena="open", floor="tile", drive_case=case), f"case{case}")
    twin.run_for(0.2)
    e = twin.params.odometry.counts_per_m
    start = twin.hardware.drive.read_position()
    trace = trace_chip(twin, twin.hardware.drive_chip)
    twin.hardware.drive.trapezoidal_move(start + round(distance_m * e), ACCELERATION_REG, max_velocity)
    twin.run_until(lambda: not twin.hardware.drive.read_status().profile_running, 60.0, poll_s=twin.chip_period_s)
    twin.run_for(1.0)  # the final position error is read a second after the profile ends
    a = trace.arrays()
    return a["time_s"], (a["command"] - start) / e, (a["actual"] - start) / e


START_MOVED_M = 0.001  # the start delay: until the robot has moved 1 mm


@dataclass
class TrapezoidCase:
    peak_velocity_m_s: float
    profile_peak_velocity_m_s: float
    accel_ripple_m_s: float
    lag_s: float
    final_position_error_m: float
    profile_acceleration_m_s2: float
    acceleration_by_step_m_s2: list[float]  # the robot's mean acceleration in each velocity step
    ramp_following_error_m: float
    start_delay_s: float


@dataclass
class TrapezoidalResult:
    cases: dict[str, TrapezoidCase]
    distance_m: float
    acceleration_reg: int
    max_velocity_reg: int


def metrics_of(t, profile, measured, distance_m, period_s: float, counts_per_m: float) -> TrapezoidCase:
    """The figures of one case (module docstring); ``period_s`` is the chips' sample period (the
    trace's spacing), ``counts_per_m`` the odometry's."""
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
    started = np.nonzero(profile > 0)[0]
    moved = np.nonzero(measured >= START_MOVED_M)[0]
    start_delay = float(t[moved[0]] - t[started[0]]) if len(started) and len(moved) else float("nan")
    middle = ramp[len(ramp) // 4: 3 * len(ramp) // 4]
    following = float(np.mean(profile[middle] - measured[middle])) if len(middle) else float("nan")
    # the velocity steps: the profile's (smoothed) velocity between k and k + 1 counts per sample
    v_counts = moving_mean(v_profile, window) * period_s * counts_per_m
    v_smooth = moving_mean(v_measured, window)
    by_step = []
    for k in range(int(np.floor(v_counts[ramp].max())) if len(ramp) else 0):
        inside = ramp[(v_counts[ramp] >= k) & (v_counts[ramp] < k + 1)]
        if len(inside) > 2:
            by_step.append(float((v_smooth[inside[-1]] - v_smooth[inside[0]]) / (t[inside[-1]] - t[inside[0]])))
    profile_accel = float(np.polyfit(t[middle], v_profile[middle], 1)[0]) if len(middle) > 2 else float("nan")
    return TrapezoidCase(float(moving_mean(v_measured, 8).max()), float(vmax),
                         float(np.sqrt(np.mean(ripple[ramp] ** 2))) if len(ramp) else 0.0, lag,
                         float(measured[-1] - distance_m), profile_accel, by_step, following, start_delay)


def section(r: TrapezoidalResult) -> list[str]:
    rows = ["| case | peak velocity | profile peak | start delay | following error on the ramp | lag at 0.75 m | "
            "accel ripple (RMS) | final error |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for case, v in r.cases.items():
        rows.append(f"| {case} | {v.peak_velocity_m_s:.3f} m/s | {v.profile_peak_velocity_m_s:.3f} m/s | "
                    f"{v.start_delay_s:.2f} s | {1000 * v.ramp_following_error_m:.1f} mm | {v.lag_s:.2f} s | "
                    f"{v.accel_ripple_m_s:.3f} m/s | {1000 * v.final_position_error_m:.1f} mm |")
    steps = max(len(v.acceleration_by_step_m_s2) for v in r.cases.values())
    rows += ["", "The robot's mean acceleration in each of the profile's velocity steps (m/s^2; the profile's own "
             f"{next(iter(r.cases.values())).profile_acceleration_m_s2:.3f}):", "",
             "| case | " + " | ".join(f"{k} to {k + 1} counts/sample" for k in range(steps)) + " |",
             "| --- |" + " --- |" * steps]
    for case, v in r.cases.items():
        cells = [f"{a:.3f}" for a in v.acceleration_by_step_m_s2] + ["-"] * (steps - len(v.acceleration_by_step_m_s2))
        rows.append(f"| {case} | " + " | ".join(cells) + " |")
    register_speed = max(v.profile_peak_velocity_m_s for v in r.cases.values())
    c2, c3 = r.cases.get("2"), r.cases.get("3")
    compare = ""
    if c2 is not None and c3 is not None and c2.ramp_following_error_m > 0:
        compare = (f" On the ramp case 3 follows {c3.ramp_following_error_m / c2.ramp_following_error_m:.1f} times as "
                   f"far behind as case 2 (their gains K are 23 and 82: a type-1 loop's ramp error goes as 1/K, "
                   f"and each case adds its friction dead band), and it starts {c3.start_delay_s - c2.start_delay_s:.2f} s later "
                   "(the profile must lead by the larger dead band before the motor breaks the gearbox free).")
    return rows + ["", f"Register velocity {r.max_velocity_reg} is {register_speed:.3f} m/s; the calibrated drive's top "
                   "speed at 12 V is 0.30 m/s (§7.2), so the twin saturates during the cruise and lags the profile, "
                   "case 3 (lower gain) more than case 2. The thesis calls 7 'the largest at which the drive can "
                   "operate': with the calibration's 30 cm/s at 12 V, velocity 7 (0.323 m/s) needs 12.9 V, a "
                   "freshly charged battery's voltage rather than the nominal 12 V the twin runs at." + compare, "",
                   "![trapezoidal](trapezoidal/trapezoidal.png)"]


# the whole 1.5 m even when quick: a shorter run never reaches velocity 7 at acceleration 1
COMPARISONS = (
    Comparison("7.2c trapezoid, acceleration 1, velocity 7, 1.5 m", "velocity 7 the drive's top",
               lambda g: f"peak {g('cases.2.peak_velocity_m_s'):.3f} m/s against the profile's "
                         f"{g('cases.2.profile_peak_velocity_m_s'):.3f}; following error on the ramp "
                         f"{1000 * g('cases.2.ramp_following_error_m'):.0f} mm (case 2), "
                         f"{1000 * g('cases.3.ramp_following_error_m'):.0f} mm (case 3); start delay "
                         f"{g('cases.2.start_delay_s'):.2f} / {g('cases.3.start_delay_s'):.2f} s",
               band=(("peak", ("cases.2.peak_velocity_m_s",), lambda x: f"{x:.3f} m/s"),
                     ("ramp error", ("cases.2.ramp_following_error_m", "cases.3.ramp_following_error_m"),
                      lambda x: f"{1000 * x:.0f} mm"),
                     ("start delay", ("cases.2.start_delay_s", "cases.3.start_delay_s"), lambda x: f"{x:.2f} s"))),
)


@SUITE.add("trapezoidal", chapter=7, place="7.2c", title="§7.2c Trapezoidal profile (Fig 7.4)",
           summary="§7.2c Fig 7.4: trapezoidal profile, acceleration 1, maximum velocity 7, 1.5 m",
           full={"distance_m": DISTANCE_M}, quick={"distance_m": DISTANCE_M}, report=section,
           comparisons=COMPARISONS)
def run(context: ExperimentContext, distance_m: float) -> TrapezoidalResult:
    distance = distance_m
    cases, traces = {}, {}
    period = context.params.controller.chip_period_s
    for case in CASES:
        t, profile, measured = run_case(context, case, distance, MAX_VELOCITY_REG)
        cases[case] = metrics_of(t, profile, measured, distance, period, context.params.odometry.counts_per_m)
        traces[case] = (t, profile, measured)
    _plot(context.out_dir / "trapezoidal.png", traces, period)
    return TrapezoidalResult(cases, distance, ACCELERATION_REG, MAX_VELOCITY_REG)


def _plot(path, traces, period_s: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, len(traces), figsize=(12, 8), sharex=True)
    for col, (case, (t, profile, measured)) in enumerate(traces.items()):
        v_measured = moving_mean(np.diff(measured, prepend=measured[0]) / period_s, 8)
        axes[0, col].plot(t, 100 * np.gradient(profile, t), "--", label="profile")
        axes[0, col].plot(t, 100 * v_measured, label="twin (odometry)")
        axes[0, col].set_ylabel("velocity (cm/s)")
        axes[0, col].set_title(f"case {case}")
        axes[1, col].plot(t, profile, "--", label="profile")
        axes[1, col].plot(t, measured, label="twin (odometry)")
        axes[1, col].set_ylabel("position (m)")
        axes[2, col].plot(t, 1000 * (profile - measured))
        axes[2, col].set_ylabel("following error (mm)")
        axes[2, col].set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Trapezoidal profile, acceleration 1, maximum velocity 7 (compare Fig 7.4)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
