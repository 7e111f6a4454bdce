"""Demo: drive a 1 m square in trapezoidal moves while the sonar fires, exercising all of the
twin (both chips, both steppers, the DC motor, the belts, EERUF, the magnetometer, the host's
odometry, the recording).

The robot starts in the cardboard-lined rectangle at (-0.5, -0.5) facing +x; each side turns
the wheels (the chassis keeps its heading: synchro-drive), then runs a trapezoidal profile in
case 3 (§7.2's choice for profiles). The metrics compare the host's odometry with ground truth:
its error comes from the modelled physics only (slip, misalignment, belt stretch, contact).
"""

from __future__ import annotations

import math

import numpy as np

from experiments.common import CHIP_PERIOD_S, steer_to
from experiments.context import ExperimentContext
from experiments.plots import plot_paths
from twin.runtime import TwinConfig
from twin.sensors.eeruf import EERUFParams

SIDE_M = 1.0
QUICK_SIDE_M = 0.3
ACCELERATION_REG = 4  # 4/256 count/sample^2 = 0.35 m/s^2
MAX_VELOCITY_REG = 5  # 5 counts/sample = 0.23 m/s


def run(context: ExperimentContext) -> dict:
    side = QUICK_SIDE_M if context.quick else SIDE_M
    config = TwinConfig(arena="rectangle", floor="tile", seed=context.seed, drive_case="3",
                        start_pose=(-0.5, -0.5, 0.0), eeruf=EERUFParams(period_s=0.2))
    twin = context.make_twin(config, "drive_square")
    counts_per_m = twin.params.odometry.counts_per_m
    rounds = []
    twin.round_listeners.append(rounds.append)
    fields = []
    twin.eeruf.start(None)
    expected_s = 4 * (side / 0.2 + 2.5)
    progress = context.progress_bar("drive-square", expected_s)
    corners = []
    start_truth = twin.truth.xy
    for k in range(4):
        steer_to(twin, 90.0 * k)
        target = twin.drive.read_command_position() + round(side * counts_per_m)
        twin.drive.trapezoidal_move(target, ACCELERATION_REG, MAX_VELOCITY_REG)
        twin.run_until(lambda: not twin.drive.read_status().profile_running, 30.0, poll_s=CHIP_PERIOD_S)
        twin.run_for(0.5)
        twin.read_magnetometer(lambda a, b: fields.append((twin.time_s, a, b)))
        twin.run_for(0.05)
        progress(twin.time_s)
        o = twin.host.odometry
        xy = twin.truth.xy - start_truth
        corners.append({"truth_m": [float(xy[0]), float(xy[1])], "odometry_m": [o.x_m, o.y_m]})
    twin.eeruf.stop()
    progress.done()

    o = twin.host.odometry
    truth = twin.truth.xy - start_truth
    readings = [r for rnd in rounds for r in rnd.raw]
    judged = [v for rnd in rounds[1:] for v, r in zip(rnd.valid, rnd.ranges_m) if r is not None]
    metrics = {
        "side_m": side,
        "sim_time_s": twin.time_s,
        "corners": corners,
        "closure_error_true_m": float(np.linalg.norm(truth)),
        "odometry_error_m": float(math.hypot(o.x_m - truth[0], o.y_m - truth[1])),
        "chassis_yaw_deg": math.degrees(twin.truth.yaw),
        "sonar_rounds": len(rounds),
        "sonar_readings": len(readings),
        "sonar_no_echo_fraction": float(np.mean([r.range_m is None for r in readings])) if readings else None,
        "eeruf_rejected_fraction": float(1 - np.mean(judged)) if judged else None,
        "magnetometer_counts": [{"t_s": t, "A": a, "B": b} for t, a, b in fields],
    }
    plot_paths(context.out_dir / "paths.png", twin, corners, rounds, title=f"drive-square ({side} m sides)")
    return metrics
