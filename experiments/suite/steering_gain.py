"""§7.2: the steering loop's gain. The robot's steering HCTL-1100 runs Position Control with
A = B = 0 and K = 40, "chosen empirically below the oscillation threshold on smooth and carpeted
floors" (controllers.md). The twin repeats the choice: for each gain K, a 30-degree step of the
wheels, then held; the loop oscillates when its error keeps hunting through zero while held.
Reported per floor: the smallest gain that oscillates, and the robot's K = 40 margin below it.
A prediction: nothing in the steering loop is fitted to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.host_api import COMPENSATOR_CASES
from experiments.common import trace_chip
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.registry import SUITE
from twin.runtime import TwinConfig

STEP_DEG = 30.0  # CHOSEN: a step of the wheels, large enough to saturate the stepper briefly
HOLD_FROM_S = 0.8  # the hold window starts here (the step settles in about 0.3 s at K = 40)
FLOORS = ("smooth", "carpet")  # §7.2
GAINS = (16, 24, 32, 40, 48, 56, 64, 72, 80, 96, 128, 192, 255)
# Oscillating: while held, the error changes sign at more than a quarter of the samples and
# spans at least 2 counts (one count of dither is the quantiser, not the loop).
HUNTING_SIGN_CHANGES = 0.25
HUNTING_SPAN_COUNTS = 2
ROBOT_GAIN = COMPENSATOR_CASES["steering"][0]  # §7.2: K = 40


@dataclass
class GainTrial:
    gain: int
    hold_span_counts: int
    hold_sign_change_fraction: float
    final_error_counts: int
    oscillates: bool


@dataclass
class SteeringGainResult:
    trials: dict[str, list[GainTrial]]  # floor -> gains in rising order
    onset_gain: dict[str, int | None]  # floor -> the smallest gain that oscillates (None: none did)
    robot_gain: int
    step_deg: float


def hold_figures(time_s: np.ndarray, error: np.ndarray) -> tuple[int, float]:
    """The held error's span (counts) and the fraction of samples at which it changes sign."""
    held = error[time_s >= HOLD_FROM_S]
    signs = np.sign(held)
    return int(held.max() - held.min()), float(np.mean(np.diff(signs) != 0)) if len(held) > 1 else 0.0


def oscillates(span_counts: int, sign_change_fraction: float) -> bool:
    return span_counts >= HUNTING_SPAN_COUNTS and sign_change_fraction > HUNTING_SIGN_CHANGES


def trial(context: ExperimentContext, floor: str, gain: int, record_s: float):
    twin = context.make_twin(TwinConfig(arena="open", floor=floor), f"{floor}_k{gain}")
    twin.hardware.steering.set_filter(gain, 0, 0)
    twin.run_for(0.3)
    trace = trace_chip(twin, twin.hardware.steer_chip)
    twin.hardware.steering.move_to(twin.hardware.steer_chip.command + round(STEP_DEG * twin.params.steering.counts_per_wheel_degree))
    twin.run_for(record_s)
    a = trace.arrays()
    error = a["command"] - a["actual"]
    span, changes = hold_figures(a["time_s"], error)
    return GainTrial(gain, span, changes, int(error[-1]), oscillates(span, changes)), (a["time_s"], error)


def section(r: SteeringGainResult) -> list[str]:
    rows = ["| floor | gain K | held error span (counts) | sign changes while held | final error | oscillates |",
            "| --- | --- | --- | --- | --- | --- |"]
    for floor, trials in r.trials.items():
        for t in trials:
            rows.append(f"| {floor} | {t.gain} | {t.hold_span_counts} | {100 * t.hold_sign_change_fraction:.0f}% | "
                        f"{t.final_error_counts} | {'yes' if t.oscillates else 'no'} |")
    lines = []
    for floor, onset in r.onset_gain.items():
        if onset is None:
            lines.append(f"on the {floor} floor no gain up to 255 oscillates")
        else:
            lines.append(f"on the {floor} floor the loop starts to oscillate at K = {onset} (the robot's K = "
                         f"{r.robot_gain} is {100 * (1 - r.robot_gain / onset):.0f}% below it)")
    below = all(o is not None and r.robot_gain < o for o in r.onset_gain.values())
    return rows + ["", f"A {r.step_deg:g}-degree step of the wheels, then held: " + "; ".join(lines) + ". The thesis "
                   f"chose K = {r.robot_gain} empirically below the threshold on both floors: the twin "
                   + ("agrees (a prediction: nothing was fitted to it)." if below else
                      "does not agree: K = 40 oscillates on the twin."), "",
                   "![steering gain](steering-gain/steering_gain.png)"]


COMPARISONS = (
    Comparison("7.2 steering gain, smooth and carpet", "K = 40, below the oscillation threshold on both",
               lambda g: "oscillates from K = " + " / ".join(str(g(f"onset_gain.{floor}")) for floor in ("smooth", "carpet"))
                         + " (smooth / carpet): K = 40 below both",
               band=(("oscillates from K =", ("onset_gain.smooth", "onset_gain.carpet"), lambda x: f"{x:.0f}"),)),
)


@SUITE.add("steering-gain", chapter=7, place="7.2", title="§7.2 The steering loop's gain on smooth and carpet floors",
           summary="§7.2: the steering loop's oscillation threshold on the smooth and carpet floors, beside K = 40",
           full={"gains": GAINS, "record_s": 1.5}, quick={"gains": (24, 40, 56, 72, 96), "record_s": 1.2},
           report=section, comparisons=COMPARISONS)
def run(context: ExperimentContext, gains: tuple[int, ...], record_s: float) -> SteeringGainResult:
    trials: dict[str, list[GainTrial]] = {}
    onset: dict[str, int | None] = {}
    traces = {}
    for floor in FLOORS:
        trials[floor] = []
        for gain in sorted(gains):
            figures, traces[(floor, gain)] = trial(context, floor, gain, record_s)
            trials[floor].append(figures)
        onset[floor] = next((t.gain for t in trials[floor] if t.oscillates), None)
    _plot(context.out_dir / "steering_gain.png", traces, onset)
    return SteeringGainResult(trials, onset, ROBOT_GAIN, STEP_DEG)


def _plot(path, traces, onset) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(FLOORS), figsize=(12, 4), sharey=True)
    for ax, floor in zip(axes, FLOORS):
        shown = [ROBOT_GAIN] + ([onset[floor]] if onset[floor] is not None else [])
        for gain in shown:
            t, error = traces[(floor, gain)]
            held = t >= HOLD_FROM_S - 0.2
            ax.plot(t[held], error[held], label=f"K = {gain}" + (" (robot)" if gain == ROBOT_GAIN else " (onset)"))
        ax.set_title(f"{floor} floor")
        ax.set_xlabel("time after the step (s)")
    axes[0].set_ylabel("steering position error (counts)")
    axes[0].legend(fontsize=8)
    fig.suptitle("The steering loop held after a 30-degree step: the robot's gain and the oscillation onset")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
