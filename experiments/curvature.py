"""§7.2d, Fig 7.5: path curvature against wheel direction. Wheels aligned as measured (wheel 2
at 0.24 and wheel 3 at 0.48 degrees from wheel 1); drive forward in Trapezoidal Profile mode at
maximum velocity 1 (about 4.6 cm/s) for 1 m; the curvature in degrees per metre (positive
anticlockwise) of the path a pen at the robot's side would trace; 16 wheel directions.

The path's direction is taken over its first and last fifths (ground truth of a point at the
robot's side); curvature = change of direction / distance travelled.
"""

from __future__ import annotations

import math

import numpy as np

from experiments.common import CHIP_PERIOD_S, steer_to
from experiments.context import ExperimentContext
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


def drive_once(context: ExperimentContext, direction_deg: float, distance_m: float, params=None) -> float:
    config = TwinConfig(arena="open", floor="tile", seed=context.seed, drive_case="3")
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
    twin.run_until(lambda: not twin.drive.read_status().profile_running, 60.0, poll_s=CHIP_PERIOD_S)
    return path_curvature_deg_per_m(np.array(pen))


def run(context: ExperimentContext) -> dict:
    count = 4 if context.quick else DIRECTIONS
    distance = 0.3 if context.quick else DISTANCE_M
    directions = [360.0 * k / count for k in range(count)]
    curvature = []
    for direction in directions:
        curvature.append(drive_once(context, direction, distance))
    _plot(context.out_dir / "curvature.png", directions, curvature)
    return {"wheel_direction_deg": directions, "curvature_deg_per_m": curvature, "distance_m": distance,
            "misalignment_deg": list(context.params.steering.misalignment_deg)}


def _plot(path, directions, curvature) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(directions, curvature, "o-")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("wheel direction (degrees)")
    ax.set_ylabel("curvature (degrees per metre, + anticlockwise)")
    ax.set_title("Path curvature against wheel direction (compare Fig 7.5)")
    ax.set_xlim(0, 360)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
