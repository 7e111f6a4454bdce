"""§7.2b, Fig 7.3: the wheels turned through 180 degrees by the steering stepper while the drive
controller holds its position, cases 1, 2 and 3; the drive controller's position error over
time. On the smooth floor as the thesis ran it, and on the carpet, the high-friction floor of its
"background" (the frame gyrating about pinned wheels, the loop driving them round under it).

What discriminates the cases is whether the drive moves at all: the chip's error must exceed
its case's dead band (the gearbox's breakaway friction over the compensator's DC gain,
controllers/design.friction_dead_band_m) before the motor breaks the gearbox free. Recorded per
case: the chip's largest and final error, how far the drive shafts turned (ground truth), the
frame's yaw during the turn, and the dead band in counts, so that the report can say in physics
terms why the cases differ or do not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.design import friction_dead_band_m
from experiments.common import trace_chip
from experiments.context import ExperimentContext
from experiments.registry import SUITE
from twin.runtime import TwinConfig

TURN_DEG = 180.0  # §7.2b
CASES = ("1", "2", "3")
FLOORS = ("smooth", "carpet")  # §7.2b's smooth floor, and its high-friction background


@dataclass
class TurnCase:
    max_abs_error_counts: int
    final_abs_error_counts: int
    steering_turned_deg: float
    drive_shaft_turned_deg: float  # the largest excursion of drive shaft 1 during the record
    frame_yaw_deg: float  # the largest excursion of the chassis's heading
    dead_band_counts: float


@dataclass
class TurnTestResult:
    cases: dict[str, dict[str, TurnCase]]  # floor -> case -> figures
    turn_deg: float
    backlash_deg: float  # the drive train's play at the drive shafts (model/params.py)


def section(r: TurnTestResult) -> list[str]:
    rows = ["| floor | case | max abs error (counts) | final abs error (counts) | dead band (counts) | "
            "drive shaft turned | frame yaw |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for floor, cases in r.cases.items():
        for case, v in cases.items():
            rows.append(f"| {floor} | {case} | {v.max_abs_error_counts} | {v.final_abs_error_counts} | "
                        f"{v.dead_band_counts:.0f} | {v.drive_shaft_turned_deg:.2f} deg | {v.frame_yaw_deg:.2f} deg |")
    everything = [v for cases in r.cases.values() for v in cases.values()]
    worst = max(v.max_abs_error_counts for v in everything)
    narrowest = min(v.dead_band_counts for v in everything)
    if worst < narrowest:
        why = (f"The cases come out alike, and the physics says why: the twin's planetary train lets the wheels roll "
               f"round their contact circles, so the turn itself asks nothing of the drive; the stepper's reaction "
               f"turns the frame by at most {max(v.frame_yaw_deg for v in everything):.2f} degrees, so the odometry "
               f"wheel is dragged by at most {worst} counts, below every case's dead band (at least "
               f"{narrowest:.0f} counts: the gearbox's breakaway friction over the compensator's DC gain). No "
               f"case moves the motor: the drive shafts turn at most "
               f"{max(v.drive_shaft_turned_deg for v in everything):.2f} degrees, the gearbox's play "
               f"(+/-{r.backlash_deg / 2:g} degree) and the belts' stretch beyond it. The error Fig 7.3 shows needs a frame that gyrates, which the "
               "twin's contact friction does not let the stepper's torque do, on either floor.")
    else:
        why = ("Where the error exceeds a case's dead band its motor breaks the gearbox free and drives the wheels "
               "round under the frame; the cases differ by how soon (their dead bands) and how hard (their gains).")
    return rows + ["", why, "", "![turn test](turn-test/turn_test.png)"]


@SUITE.add("turn-test", chapter=7, place="7.2b", title="§7.2b Holding position during a turn on the spot (Fig 7.3)",
           summary="§7.2b Fig 7.3: wheels turned 180 degrees while the drive holds, cases 1, 2, 3, smooth and carpet",
           full={"record_s": 4.5}, quick={"record_s": 4.5}, report=section)  # the carpet's turn takes 3.4 s
def run(context: ExperimentContext, record_s: float) -> TurnTestResult:
    cases: dict[str, dict[str, TurnCase]] = {}
    traces = {}
    for floor in FLOORS:
        cases[floor] = {}
        for case in CASES:
            cases[floor][case], traces[(floor, case)] = turn_once(context, floor, case, record_s)
    _plot(context.out_dir / "turn_test.png", traces)
    return TurnTestResult(cases, TURN_DEG, context.params.drive.backlash_deg)


def turn_once(context: ExperimentContext, floor: str, case: str, record_s: float):
    twin = context.make_twin(TwinConfig(arena="open", floor=floor, seed=context.seed, drive_case=case),
                             f"{floor}_case{case}")
    twin.run_for(0.2)
    shaft = twin.model.joint("drive_shaft_1").qposadr[0]
    shaft0, yaw0 = float(twin.data.qpos[shaft]), twin.truth.yaw
    excursion = {"shaft": 0.0, "yaw": 0.0}

    def watch(_t: float) -> None:
        excursion["shaft"] = max(excursion["shaft"], abs(float(twin.data.qpos[shaft]) - shaft0))
        excursion["yaw"] = max(excursion["yaw"], abs(math.remainder(twin.truth.yaw - yaw0, 2 * math.pi)))

    trace = trace_chip(twin, twin.drive_chip)
    twin.scheduler.every(twin.chip_period_s, watch, "turn.watch", phase_s=twin.time_s)
    twin.steering.move_to(twin.steer_chip.command + round(TURN_DEG * twin.params.steering.counts_per_wheel_degree))
    twin.run_for(record_s)
    a = trace.arrays()
    error = a["command"] - a["actual"]
    dead_band = friction_dead_band_m(case, twin.params) * twin.params.odometry.counts_per_m
    figures = TurnCase(int(np.abs(error).max()), int(abs(error[-1])),
                       float(np.degrees(twin.data.qpos[twin.model.joint("steer_1").qposadr[0]])),
                       math.degrees(excursion["shaft"]), math.degrees(excursion["yaw"]), float(dead_band))
    return figures, (a["time_s"], error)


def _plot(path, traces) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(FLOORS), figsize=(12, 4), sharey=True)
    for ax, floor in zip(axes, FLOORS):
        for case in CASES:
            t, error = traces[(floor, case)]
            ax.plot(t, error, label=f"case {case}")
        ax.set_title(f"{floor} floor")
        ax.set_xlabel("time (s)")
    axes[0].set_ylabel("drive position error (counts)")
    axes[0].legend()
    fig.suptitle("Holding position while the wheels turn 180 degrees (compare Fig 7.3)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
