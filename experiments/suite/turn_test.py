"""§7.2b, Fig 7.3: on a smooth floor, the wheels turned through 180 degrees by the steering
stepper while the drive controller holds its position, cases 1, 2 and 3; the drive
controller's position error over time.

With the planetary train the wheels roll round their contact circles, so an ideal mechanism
needs no drive motion at all; whatever error the drive chip sees comes from the physics (the
spin resistance, belt stretch and the steering's reaction through the chassis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from experiments.common import trace_chip
from experiments.context import ExperimentContext
from experiments.registry import SUITE
from twin.runtime import TwinConfig

TURN_DEG = 180.0  # §7.2b
CASES = ("1", "2", "3")


@dataclass
class TurnCase:
    max_abs_error_counts: int
    final_abs_error_counts: int
    steering_turned_deg: float


@dataclass
class TurnTestResult:
    cases: dict[str, TurnCase]
    turn_deg: float
    floor: str


def section(r: TurnTestResult) -> list[str]:
    rows = ["| case | max abs error (counts) | final abs error (counts) |", "| --- | --- | --- |"]
    for case, v in r.cases.items():
        rows.append(f"| {case} | {v.max_abs_error_counts} | {v.final_abs_error_counts} |")
    return rows + ["", "On the smooth floor the planetary train lets the wheels roll round their contact circles, so the "
                   "drive chip sees only a few counts of error: a prediction (Fig 7.3 has no calibration role). The "
                   "high-friction behaviour the thesis describes (frame gyrating about pinned wheels) needs the tyres' "
                   "spin friction at the contact, which the model lumps into the steering shafts (model card).", "",
                   "![turn test](turn-test/turn_test.png)"]


@SUITE.add("turn-test", chapter=7, place="7.2b", title="§7.2b Holding position during a turn on the spot (Fig 7.3)",
           summary="§7.2b Fig 7.3: wheels turned 180 degrees while the drive holds, cases 1, 2, 3",
           full={"record_s": 3.0}, quick={"record_s": 1.5}, report=section)
def run(context: ExperimentContext, record_s: float) -> TurnTestResult:
    cases, traces = {}, {}
    for case in CASES:
        twin = context.make_twin(TwinConfig(arena="open", floor="smooth", seed=context.seed, drive_case=case),
                                 f"case{case}")
        twin.run_for(0.2)
        trace = trace_chip(twin, twin.drive_chip)
        twin.steering.move_to(twin.steer_chip.command + round(TURN_DEG * twin.params.steering.counts_per_wheel_degree))
        twin.run_for(record_s)
        a = trace.arrays()
        error = a["command"] - a["actual"]
        cases[case] = TurnCase(int(np.abs(error).max()), int(abs(error[-1])),
                               float(np.degrees(twin.data.qpos[twin.model.joint("steer_1").qposadr[0]])))
        traces[case] = (a["time_s"], error)
    _plot(context.out_dir / "turn_test.png", traces)
    return TurnTestResult(cases, TURN_DEG, "smooth")


def _plot(path, traces) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for case, (t, error) in traces.items():
        ax.plot(t, error, label=f"case {case}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("drive position error (counts)")
    ax.set_title("Holding position while the wheels turn 180 degrees (compare Fig 7.3)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
