"""§7.2a, Fig 7.2: a 0.1 m position step to the drive controller in Position Control, cases 1,
2 and 3 (controllers.md), on office tile. Recorded: the odometry's counts (the chip's actual
position) and ground truth, for 3 s; reported beside the linear design model's step.

Figures: rise 10-90% of the final value, overshoot over the final value, time to the first
peak, settling to 5%, final value (python-control's step_info on the twin's trace).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.design import continuous_closed_loop, friction_dead_band_m, step_metrics
from experiments.common import trace_chip
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.registry import SUITE
from model.params import DEFAULT_PARAMS
from model.thesis import STEP_CASE_1
from twin.runtime import TwinConfig

STEP_M = STEP_CASE_1["step_m"]  # §7.2a
CASES = ("1", "2", "3")
RECORD_S = 3.0  # CHOSEN: each step recorded this long in the full run


@dataclass
class StepFigures:
    """A step's figures (python-control's step_info, SI units); the rise to the first crossing
    of the final value too: the thesis's own rise time (its t_p - t_r = 0.16 s matches its
    model's 0.166 s only so, calibration/RESULTS.md)."""

    rise_time_s: float | None
    overshoot_pct: float
    peak_time_s: float | None
    settling_time_s: float | None
    final_value_m: float
    rise_time_0_100_s: float | None


@dataclass
class TwinStep(StepFigures):
    """A case on the twin: its figures, where the ground truth came to rest, how long the motor
    command was saturated, the dead band the gearbox friction leaves the loop."""

    final_value_truth_m: float
    saturated_s: float
    friction_dead_band_m: float | None


@dataclass
class StepResponseResult:
    cases: dict[str, TwinStep]
    linear_model: dict[str, StepFigures]
    step_m: float
    floor: str


def step_figures(t, y, final=None) -> StepFigures:
    """The step's figures (SI units), the thesis's 0-100% rise too."""
    m = step_metrics(t, y, final)
    final_value = m["final_value"]
    reached = np.nonzero(np.asarray(y) >= final_value)[0]
    return StepFigures(m["rise_time_s"], m["overshoot_pct"], m["peak_time_s"], m["settling_time_s"], final_value,
                       float(t[reached[0]]) if len(reached) else None)


def measure_step(context: ExperimentContext, case: str, seconds: float = RECORD_S, floor: str = "tile") -> StepFigures:
    """The figures of the 0.1 m step (§7.2a) in compensator ``case`` on ``floor``, recorded for
    ``seconds``, on a twin made through ``context`` (its parameters, seed and overrides): what
    calibration fits the case-1 target to (calibration/targets.py)."""
    t, y, _, _ = _step_on_twin(context, case, seconds, floor)
    return step_figures(t, y)


def _step_on_twin(context: ExperimentContext, case: str, seconds: float, floor: str = "tile"):
    """One case's step: the times, the odometry's position and the truth's (m from the start), the motor command."""
    twin = context.make_twin(TwinConfig(arena="open", floor=floor, drive_case=case), f"case{case}")
    twin.run_for(0.2)
    counts_per_m = twin.params.odometry.counts_per_m
    start = twin.hardware.drive.read_position()
    x0 = twin.experimenter.truth.xy[0]
    trace = trace_chip(twin, twin.hardware.drive_chip, truth=lambda: twin.experimenter.truth.xy[0] - x0)
    twin.hardware.drive.move_to(start + round(STEP_M * counts_per_m))
    twin.run_for(seconds)
    a = trace.arrays()
    return a["time_s"], (a["actual"] - start) / counts_per_m, a["truth_m"], a["motor_command"]


def _fmt(value, unit: str = "", scale: float = 1.0, digits: int = 2) -> str:
    return "-" if value is None else f"{value * scale:.{digits}f}{unit}"


def section(r: StepResponseResult) -> list[str]:
    """The cases beside the thesis's case-1 figures and the linear model's."""
    thesis = STEP_CASE_1
    rows = ["| case | figure | thesis (measured) | twin | linear model |", "| --- | --- | --- | --- | --- |"]
    for case in CASES:
        tw, lm = r.cases[case], r.linear_model[case]
        for key, label, unit in (("rise_time_0_100_s", "rise 0-100%", " s"), ("rise_time_s", "rise 10-90%", " s"),
                                 ("overshoot_pct", "overshoot", "%"),
                                 ("peak_time_s", "first peak", " s"), ("settling_time_s", "5% settling", " s")):
            figure = _fmt(thesis[key], unit) if case == "1" and key in thesis and r.floor == "tile" else "-"
            rows.append(f"| {case} | {label} | {figure} | {_fmt(getattr(tw, key), unit)} | "
                        f"{_fmt(getattr(lm, key), unit)} |")
        rows.append(f"| {case} | final value | {'short of 0.1 m' if case == '1' and r.floor == 'tile' else '-'} | "
                    f"{_fmt(tw.final_value_m, ' m', digits=4)} (dead band +/- "
                    f"{_fmt(tw.friction_dead_band_m, ' mm', 1000, 1)}) | 0.1 m |")
    c1, c2, c3 = (r.cases[c] for c in CASES)
    side = "past" if c1.final_value_m > STEP_M else "short of"
    inside = abs(c1.final_value_m - STEP_M) <= (c1.friction_dead_band_m or 0) + 1e-4
    if r.floor != "tile":
        return rows + ["", carpet_verdict(r), "", f"![step response]({SUITE_NAMES[r.floor]}/step_response.png)"]
    verdict = ("Case 1 is a calibration target: the gearbox's sliding friction and breakaway ratio are fitted, with "
               f"the motor's K and R, to its overshoot ({c1.overshoot_pct:.1f}% against "
               f"{thesis['overshoot_pct']:.0f}%) and its final value short of the command (calibration/RESULTS.md), "
               "the bridge coasting in the PWM's off-time as the robot's AND-gated bridge does. The rest follows: the "
               f"thesis's rise is to the first crossing of the final value (its t_p - t_r = "
               f"{thesis['peak_minus_rise_s']:.2f} s matches its model's 0.166 s only so): the twin's is "
               f"{c1.rise_time_0_100_s or 0:.2f} s against {thesis['rise_time_0_100_s']:.2f} s, its first peak "
               f"{c1.peak_time_s or 0:.2f} s against {thesis['peak_time_s']:.2f} s, both longer than the linear "
               f"model's because the motor saturates for {c1.saturated_s:.2f} s, as the thesis explains. It comes to "
               f"rest {abs(c1.final_value_m - STEP_M) * 1000:.2f} mm {side} the command, "
               f"{'inside' if inside else 'outside'} the friction's dead band; the robot stopped short of it: that "
               f"part of the target is {'not met' if side == 'past' else 'met'} (where a loop with static friction "
               "stops is sensitive to everything: a count either way, calibration/RESULTS.md). Cases 2 and 3 are "
               "predictions: "
               "the coasting bridge damps the motor only while it is on, so case 3, critically damped in the linear "
               f"model, overshoots by {c3.overshoot_pct:.1f}% and stops {abs(c3.final_value_m - STEP_M) * 1000:.1f} mm "
               f"from the command (its dead band {(c3.friction_dead_band_m or 0) * 1000:.1f} mm), case 2 by "
               f"{c2.overshoot_pct:.1f}%.")
    return rows + ["", verdict, "", "![step response](step-response/step_response.png)"]


SUITE_NAMES = {"tile": "step-response", "carpet": "step-response-carpet"}


def carpet_verdict(r: StepResponseResult) -> str:
    """The carpet's step beside the tile's calibration: a prediction of the floor's effect."""
    c1, c2, c3 = (r.cases[c] for c in CASES)
    return (f"On the {r.floor} (a prediction: the calibration is on tile) the higher rolling resistance adds to the "
            f"gearbox's friction: case 1 overshoots by {c1.overshoot_pct:.1f}% and comes to rest at "
            f"{1000 * c1.final_value_m:.1f} mm, case 2 by {c2.overshoot_pct:.1f}% at {1000 * c2.final_value_m:.1f} mm, "
            f"case 3 by {c3.overshoot_pct:.1f}% at {1000 * c3.final_value_m:.1f} mm, against the tile's run in "
            "`step-response`.")


def _case_1_twin(g) -> str:
    final = g("cases.1.final_value_m") - STEP_CASE_1["step_m"]
    drive = DEFAULT_PARAMS.drive
    return (f"overshoot {g('cases.1.overshoot_pct'):.1f}% (fitted: gearbox friction {drive.gearbox_friction_nm:g} N m "
            f"sliding, breakaway {drive.gearbox_breakaway_ratio:g} times it); rise {g('cases.1.rise_time_0_100_s'):.2f} s, "
            f"peak {g('cases.1.peak_time_s'):.2f} s; at rest {1000 * abs(final):.2f} mm "
            f"{'**past**' if final > 0 else 'short of'} the command (dead band +/- "
            f"{1000 * g('cases.1.friction_dead_band_m'):.1f} mm)")


def _mm(x: float) -> str:
    return f"{1000 * x:.1f} mm"


def _pct(x: float) -> str:
    return f"{x:.1f}%"


COMPARISONS = (
    Comparison("7.2a case-1 step (target)",
               f"overshoot {STEP_CASE_1['overshoot_pct']:g}%, rise {STEP_CASE_1['rise_time_0_100_s']:g} s (to the final "
               f"value), peak {STEP_CASE_1['peak_time_s']:g} s, short of the command", _case_1_twin,
               band=(("at rest", ("cases.1.final_value_m",), lambda x: f"{1000 * x:.2f} mm"),
                     ("dead band +/-", ("cases.1.friction_dead_band_m",), _mm))),
    Comparison("7.2a cases 2, 3", "- (the linear model: lead compensation, critically damped)",
               lambda g: f"rise 10-90% {g('cases.2.rise_time_s'):.2f} / {g('cases.3.rise_time_s'):.2f} s, overshoot "
                         f"{g('cases.2.overshoot_pct'):.1f} / {g('cases.3.overshoot_pct'):.1f}%",
               band=(("rise 10-90%", ("cases.2.rise_time_s", "cases.3.rise_time_s"), lambda x: f"{x:.2f} s"),
                     ("overshoot", ("cases.2.overshoot_pct", "cases.3.overshoot_pct"), _pct))),
)
CARPET_COMPARISONS = (
    Comparison("7.2a on carpet", "-",
               lambda g: f"case-1 overshoot {g('cases.1.overshoot_pct'):.1f}%, at rest "
                         f"{1000 * g('cases.1.final_value_m'):.1f} mm (a prediction)",
               band=(("case-1 overshoot", ("cases.1.overshoot_pct",), _pct), ("at rest", ("cases.1.final_value_m",), _mm))),
)


@SUITE.add("step-response", chapter=7, place="7.2a", title="§7.2a Step response of the drive (Fig 7.2)",
           summary="§7.2a Fig 7.2: a 0.1 m position step, cases 1, 2, 3, beside the linear model",
           full={"record_s": RECORD_S}, quick={"record_s": 1.5}, report=section, variant={"floor": "tile"},
           comparisons=COMPARISONS)
def run(context: ExperimentContext, record_s: float, floor: str) -> StepResponseResult:
    cases, model, traces = {}, {}, {}
    for case in CASES:
        t, y, truth, mc = _step_on_twin(context, case, record_s, floor)
        traces[case] = (t, y, truth, mc)
        cases[case] = TwinStep(**vars(step_figures(t, y)), final_value_truth_m=float(truth[-1]),
                               saturated_s=float(np.sum(np.abs(mc) >= 100) * (t[1] - t[0])),
                               friction_dead_band_m=friction_dead_band_m(case, context.params))
        _, ym = control_step(case, t)
        model[case] = step_figures(t, ym, STEP_M)
    _plot(context.out_dir / "step_response.png", traces, model_traces={c: control_step(c, traces[c][0])[1] for c in CASES},
          floor=floor)
    return StepResponseResult(cases, model, STEP_M, floor)


SUITE.add("step-response-carpet", chapter=7, place="7.2a", title="§7.2a Step response of the drive on carpet",
          summary="§7.2a on the carpet: the same 0.1 m step, cases 1, 2, 3 (a prediction)",
          full={"record_s": RECORD_S}, quick={"record_s": 1.5}, report=section, variant={"floor": "carpet"},
          comparisons=CARPET_COMPARISONS)(run)


def control_step(case: str, t: np.ndarray):
    import control

    _, y = control.step_response(continuous_closed_loop(case), t)
    return t, STEP_M * np.asarray(y).ravel()


def _plot(path, traces, model_traces, floor: str) -> None:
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
    fig.suptitle(f"Step response of the drive, 0.1 m, {floor} (compare Fig 7.2)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
