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
from dataclasses import dataclass

import numpy as np

from twin.api import steer_to
from experiments.context import ExperimentContext
from model.params import DEFAULT_PARAMS
from experiments.plots import plot_paths
from experiments.registry import SUITE
from twin.runtime import TwinConfig
from twin.sensors.eeruf import EERUFParams

SIDE_M = 1.0
QUICK_SIDE_M = 0.3
ACCELERATION_REG = 4  # 4/256 count/sample^2 = 0.35 m/s^2
MAX_VELOCITY_REG = 5  # 5 counts/sample = 0.23 m/s


@dataclass
class Corner:
    truth_m: tuple[float, float]
    odometry_m: tuple[float, float]


@dataclass
class MagnetometerReading:
    t_s: float
    A: int
    B: int


@dataclass
class DriveSquareResult:
    side_m: float
    sim_time_s: float
    corners: list[Corner]
    closure_error_true_m: float
    odometry_error_m: float
    chassis_yaw_deg: float
    sonar_rounds: int
    sonar_readings: int
    sonar_no_echo_fraction: float | None
    eeruf_rejected_fraction: float | None
    magnetometer_counts: list[MagnetometerReading]


def section(r: DriveSquareResult) -> list[str]:
    speed = MAX_VELOCITY_REG / DEFAULT_PARAMS.odometry.counts_per_m / DEFAULT_PARAMS.controller.chip_period_s
    rejected = "-" if r.eeruf_rejected_fraction is None else f"{100 * r.eeruf_rejected_fraction:.0f}%"
    return ["Both chips, both steppers, the DC motor and its belts, EERUF sonar at 200 ms, the magnetometer and the",
            "host's odometry, in the cardboard rectangle. The odometry's error comes from the modelled physics only.", "",
            "| measure | value |", "| --- | --- |",
            f"| simulated time | {r.sim_time_s:.1f} s |",
            f"| true closure error of the square | {100 * r.closure_error_true_m:.1f} cm |",
            f"| odometry against ground truth at the end | {100 * r.odometry_error_m:.1f} cm over {4 * r.side_m:.0f} m |",
            f"| chassis yaw at the end | {r.chassis_yaw_deg:.2f} degrees |",
            f"| sonar readings | {r.sonar_readings} in {r.sonar_rounds} rounds |",
            f"| EERUF rejections while moving at {speed:.2f} m/s | {rejected} |",
            "", "![drive-square](drive-square/paths.png)", "",
            "Recording: `drive-square/recording.rrd` (`twin view` it on a machine with a display)."]


@SUITE.add("drive-square", chapter=None, place="demo.1", title="Demo: a 1 m square on the whole twin",
           summary="demo: a 1 m square in trapezoidal moves while the sonar fires (all of the twin)",
           full={"side_m": SIDE_M}, quick={"side_m": QUICK_SIDE_M}, report=section)
def run(context: ExperimentContext, side_m: float) -> DriveSquareResult:
    side = side_m
    config = TwinConfig(arena="rectangle", floor="tile", drive_case="3",
                        start_pose=(-0.5, -0.5, 0.0), eeruf=EERUFParams(period_s=0.2))
    twin = context.make_twin(config, "drive_square")
    counts_per_m = twin.params.odometry.counts_per_m
    rounds = []
    twin.hardware.sensing.rounds.subscribe(rounds.append)
    fields = []
    twin.hardware.sensing.start(None)
    expected_s = 4 * (side / 0.2 + 2.5)
    progress = context.progress_bar("drive-square", expected_s)
    corners = []
    start_truth = twin.experimenter.truth.xy
    for k in range(4):
        steer_to(twin, 90.0 * k)
        target = twin.hardware.drive.read_command_position() + round(side * counts_per_m)
        twin.hardware.drive.trapezoidal_move(target, ACCELERATION_REG, MAX_VELOCITY_REG)
        twin.run_until(lambda: not twin.hardware.drive.read_status().profile_running, 30.0, poll_s=twin.chip_period_s)
        twin.run_for(0.5)
        twin.hardware.read_magnetometer(lambda a, b: fields.append((twin.time_s, a, b)))
        twin.run_for(0.05)
        progress(twin.time_s)
        o = twin.robot.odometry
        xy = twin.experimenter.truth.xy - start_truth
        corners.append(Corner((float(xy[0]), float(xy[1])), (o.x_m, o.y_m)))
    twin.hardware.sensing.stop()
    progress.done()

    o = twin.robot.odometry
    truth = twin.experimenter.truth.xy - start_truth
    readings = [r for rnd in rounds for r in rnd.raw]
    judged = [v for rnd in rounds[1:] for v, r in zip(rnd.valid, rnd.ranges_m) if r is not None]
    metrics = DriveSquareResult(
        side, twin.time_s, corners, float(np.linalg.norm(truth)), float(math.hypot(o.x_m - truth[0], o.y_m - truth[1])),
        math.degrees(twin.experimenter.truth.yaw), len(rounds), len(readings),
        float(np.mean([r.range_m is None for r in readings])) if readings else None,
        float(1 - np.mean(judged)) if judged else None,
        [MagnetometerReading(t, int(a), int(b)) for t, a, b in fields])
    plot_paths(context.out_dir / "paths.png", twin, corners, rounds, title=f"drive-square ({side} m sides)")
    return metrics
