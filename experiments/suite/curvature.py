"""§7.2d, Fig 7.5: path curvature against wheel direction. Wheels aligned as measured (wheel 2
at 0.24 and wheel 3 at 0.48 degrees from wheel 1); drive forward in Trapezoidal Profile mode at
maximum velocity 1 (about 4.6 cm/s) for 1 m; the curvature in degrees per metre (positive
anticlockwise) of the path a pen at the robot's side would trace; 16 wheel directions.

The path's direction is taken over its first and last fifths (ground truth of a point at the
robot's side); curvature = change of direction / distance travelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.api import steer_to
from experiments.context import ExperimentContext
from experiments.registry import SUITE
from twin.runtime import Twin, TwinConfig

DISTANCE_M = 1.0
DIRECTIONS = 16
ACCELERATION_REG = 1
MAX_VELOCITY_REG = 1  # §7.2d
PEN_OFFSET_M = 0.21  # the pen at the robot's side (CHOSEN: just outside the 20 cm radius)


def path_curvature_deg_per_m(points: np.ndarray) -> float:
    """Direction change per metre between the first and the last fifth of a path."""
    n = len(points)
    fifth = max(2, n // 5)
    d0 = points[fifth] - points[0]
    d1 = points[-1] - points[-1 - fifth]
    turn = math.atan2(d0[0] * d1[1] - d0[1] * d1[0], d0 @ d1)
    length = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    mid = 0.5 * (np.linalg.norm(d0) + np.linalg.norm(d1))
    return math.degrees(turn) / max(length - mid, 1e-9)


def drive_once(context: ExperimentContext, direction_deg: float, distance_m: float, params=None,
               floor: str = "tile") -> float:
    config = TwinConfig(arena="open", floor=floor, seed=context.seed, drive_case="3")
    if params is None:
        twin = context.make_twin(config, f"dir{direction_deg:g}")
    else:  # a variant of the robot (the tests' aligned wheels), not recorded
        twin = Twin(config, params)
    steer_to(twin, direction_deg)
    e = twin.params.odometry.counts_per_m
    twin.drive.trapezoidal_move(twin.drive.read_command_position() + round(distance_m * e), ACCELERATION_REG,
                                MAX_VELOCITY_REG)
    pen = []
    side = math.radians(direction_deg) - math.pi / 2  # the pen on the robot's right of its travel

    def record(t: float) -> None:
        yaw = twin.truth.yaw
        x, y = twin.truth.xy
        pen.append((x + PEN_OFFSET_M * math.cos(yaw + side), y + PEN_OFFSET_M * math.sin(yaw + side)))

    twin.scheduler.every(0.05, record, "pen", phase_s=twin.time_s)
    twin.run_until(lambda: not twin.drive.read_status().profile_running, 60.0, poll_s=twin.chip_period_s)
    return path_curvature_deg_per_m(np.array(pen))


@dataclass
class CurvatureResult:
    wheel_direction_deg: list[float]
    curvature_deg_per_m: list[float]
    distance_m: float
    misalignment_deg: list[float]
    max_abs_curvature_deg_per_m: float  # the headline figure, for sweeps and summaries
    floor: str


def section(r: CurvatureResult) -> list[str]:
    rows = ["| wheel direction | curvature (deg/m) |", "| --- | --- |"]
    for d, c in zip(r.wheel_direction_deg, r.curvature_deg_per_m):
        rows.append(f"| {d:.1f} | {c:+.2f} |")
    misalignment = ", ".join(f"{m:g}" for m in r.misalignment_deg[1:])
    name = "curvature" if r.floor == "tile" else f"curvature-{r.floor}"
    return rows + ["", f"On the {r.floor}. A prediction: it arises from the misalignment ({misalignment} degrees as measured, §7.2d), the elastic "
                   "steering belt and the offset wheels' direction-dependent loads (with the wheels aligned it falls "
                   "below 0.1 degree per metre, tests/test_mechanism.py). The spec restates no numbers of Fig 7.5 to "
                   "set beside it; compare the plot with the figure.", "",
                   f"![curvature]({name}/curvature.png)"]


@SUITE.add("curvature", chapter=7, place="7.2d", title="§7.2d Path curvature against wheel direction (Fig 7.5)",
           summary="§7.2d Fig 7.5: path curvature against wheel direction, 16 directions, 1 m",
           full={"directions": DIRECTIONS, "distance_m": DISTANCE_M}, quick={"directions": 4, "distance_m": 0.3},
           report=section, variant={"floor": "tile"})
def run(context: ExperimentContext, directions: int, distance_m: float, floor: str) -> CurvatureResult:
    distance = distance_m
    directions = [360.0 * k / directions for k in range(directions)]
    curvature = []
    for direction in directions:
        curvature.append(drive_once(context, direction, distance, floor=floor))
    _plot(context.out_dir / "curvature.png", directions, curvature, floor)
    return CurvatureResult(directions, curvature, distance, list(context.params.steering.misalignment_deg),
                           max(abs(c) for c in curvature), floor)


SUITE.add("curvature-carpet", chapter=7, place="7.2d", title="§7.2d Path curvature against wheel direction on carpet",
          summary="§7.2d on the carpet: path curvature against wheel direction (a prediction)",
          full={"directions": DIRECTIONS, "distance_m": DISTANCE_M}, quick={"directions": 4, "distance_m": 0.3},
          report=section, variant={"floor": "carpet"})(run)


def _plot(path, directions, curvature, floor: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(directions, curvature, "o-")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("wheel direction (degrees)")
    ax.set_ylabel("curvature (degrees per metre, + anticlockwise)")
    ax.set_title(f"Path curvature against wheel direction, {floor} (compare Fig 7.5)")
    ax.set_xlim(0, 360)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
