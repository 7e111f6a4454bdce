"""§7.2a, Fig 7.2: a 0.1 m position step to the drive controller in Position Control, cases 1,
2 and 3 (controllers.md), on office tile. Recorded: the odometry's counts (the chip's actual
position) and ground truth, for 3 s; reported beside the linear design model's step.

Figures: rise 10-90% of the final value, overshoot over the final value, time to the first
peak, settling to 5%, final value (python-control's step_info on the twin's trace).
"""

from __future__ import annotations

import numpy as np

from calibration.design import continuous_closed_loop, friction_dead_band_m, step_metrics
from experiments.common import trace_chip
from experiments.context import ExperimentContext
from twin.runtime import TwinConfig

STEP_M = 0.1  # §7.2a
RECORD_S = 3.0
CASES = ("1", "2", "3")
# §7.2a, the calibration target (case 1 as measured on the robot); its rise is 0-100%
THESIS_CASE_1 = {"rise_time_0_100_s": 0.48, "overshoot_pct": 24.0, "peak_time_s": 0.64}


def step_figures(t, y, final=None) -> dict:
    """The step's figures as metrics.json writes them (SI units), the thesis's 0-100% rise too."""
    m = step_metrics(t, y, final)
    final_value = m["final_value"]
    reached = np.nonzero(np.asarray(y) >= final_value)[0]
    return {"rise_time_s": m["rise_time_s"], "overshoot_pct": m["overshoot_pct"], "peak_time_s": m["peak_time_s"],
            "settling_time_s": m["settling_time_s"], "final_value_m": final_value,
            # the thesis's own rise time is to the first crossing of the final value: its
            # t_p - t_r = 0.16 s matches its model's 0.166 s only so (calibration/RESULTS.md)
            "rise_time_0_100_s": float(t[reached[0]]) if len(reached) else None}


def step_on_twin(context: ExperimentContext, case: str, seconds: float = RECORD_S):
    twin = context.make_twin(TwinConfig(arena="open", floor="tile", seed=context.seed, drive_case=case), f"case{case}")
    twin.run_for(0.2)
    counts_per_m = twin.params.odometry.counts_per_m
    start = twin.drive.read_position()
    x0 = twin.truth.xy[0]
    trace = trace_chip(twin, twin.drive_chip, truth=lambda: twin.truth.xy[0] - x0)
    twin.drive.move_to(start + round(STEP_M * counts_per_m))
    twin.run_for(seconds)
    a = trace.arrays()
    return a["time_s"], (a["actual"] - start) / counts_per_m, a["truth_m"], a["motor_command"]


def run(context: ExperimentContext) -> dict:
    seconds = 1.5 if context.quick else RECORD_S
    cases, model, traces = {}, {}, {}
    for case in CASES:
        t, y, truth, mc = step_on_twin(context, case, seconds)
        traces[case] = (t, y, truth, mc)
        cases[case] = step_figures(t, y)
        cases[case]["final_value_truth_m"] = float(truth[-1])
        cases[case]["saturated_s"] = float(np.sum(np.abs(mc) >= 100) * (t[1] - t[0]))
        cases[case]["friction_dead_band_m"] = friction_dead_band_m(case, context.params)
        _, ym = control_step(case, t)
        model[case] = step_figures(t, ym, STEP_M)
    _plot(context.out_dir / "step_response.png", traces, model_traces={c: control_step(c, traces[c][0])[1] for c in CASES})
    return {"cases": cases, "linear_model": model, "thesis_case_1": THESIS_CASE_1, "step_m": STEP_M}


def control_step(case: str, t: np.ndarray):
    import control

    _, y = control.step_response(continuous_closed_loop(case), t)
    return t, STEP_M * np.asarray(y).ravel()


def _plot(path, traces, model_traces) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, case in zip(axes, CASES):
        t, y, truth, _ = traces[case]
        ax.plot(t, 100 * y, label="twin: odometry")
        ax.plot(t, 100 * truth, ":", label="twin: ground truth")
        ax.plot(t, 100 * model_traces[case], "--", label="linear model (§7.2)")
        ax.axhline(100 * STEP_M, color="0.6", lw=0.8)
        ax.set_title(f"case {case}")
        ax.set_xlabel("time (s)")
        ax.set_xlim(0, t[-1])
        ax.set_ylim(0, 14)
    axes[0].set_ylabel("position (cm)")
    axes[0].legend(loc="lower right", fontsize=8)
    fig.suptitle("Step response of the drive, 0.1 m (compare Fig 7.2)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
