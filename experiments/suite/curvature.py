"""§7.2d, Fig 7.5: path curvature against wheel direction. Wheels aligned as measured (wheel 2
at 0.24 and wheel 3 at 0.48 degrees from wheel 1); drive forward in Trapezoidal Profile mode at
maximum velocity 1 (about 4.6 cm/s) for 1 m; the curvature in degrees per metre (positive
anticlockwise) of the path a pen at the robot's side would trace; 16 wheel directions.

The path's direction is taken over its first and last fifths (ground truth of a point at the
robot's side); curvature = change of direction / distance travelled.

Beside it, so that the report can say which mechanism makes which part (issue 24, item 5), each
drive wheel's mean normal load (N, from MuJoCo's contact forces between its tyre and the floor)
and its slip angle: the angle (degrees, positive to the left) between the wheel's heading, its
rolling direction (normal to its axle, in the floor's plane), and the direction its centre
actually travels (the wheel's centre sits above its contact point, so this is the lateral slip
velocity of the contact over its forward speed, as an angle), taken over the path's steady
middle, between its first and last fifths, weighted by distance. Misaligned wheels cannot all
roll along the one path the frame takes: their slip angles show how the three share the
misalignment between them, their loads where the offset wheels put the weight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.registry import SUITE
from model.scene import static_wheel_load_n
from twin.api import steer_to
from twin.runtime import Twin, TwinConfig

DISTANCE_M = 1.0
DIRECTIONS = 16
ACCELERATION_REG = 1
MAX_VELOCITY_REG = 1  # §7.2d
PEN_OFFSET_M = 0.21  # the pen at the robot's side (CHOSEN: just outside the 20 cm radius)
STEER_TIMEOUT_S = 60.0  # CHOSEN: the wheels' turn before the drive (on the carpet the patches slow an
# anticlockwise turn to about 4 degrees per second: 180 degrees in 50 s); a turn still unsettled is reported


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


@dataclass
class CurvatureRun:
    """One drive: the pen's curvature and, per drive wheel (1, 2, 3), its mean load and slip angle."""

    curvature_deg_per_m: float
    wheel_load_n: list[float]
    wheel_slip_deg: list[float]
    steering_settled: bool  # the wheels had settled at their direction before the drive began


WHEELS = ("1", "2", "3")
LOAD_SLIP_R = 0.3  # CHOSEN: the correlation the section calls a relation between load and slip


def tyre_normal_n(model: mujoco.MjModel, data: mujoco.MjData, tyre_geom: int, floor_geom: int) -> float:
    """The normal force (N) between ``tyre_geom`` and the floor: the sum over their contacts."""
    force, total = np.zeros(6), 0.0
    for i in range(data.ncon):
        c = data.contact[i]
        if {int(c.geom1), int(c.geom2)} == {tyre_geom, floor_geom}:
            mujoco.mj_contactForce(model, data, i, force)
            total += force[0]
    return total


def drive_once(context: ExperimentContext, direction_deg: float, distance_m: float, params=None,
               floor: str = "tile") -> CurvatureRun:
    config = TwinConfig(arena="open", floor=floor, drive_case="3")
    if params is None:
        twin = context.make_twin(config, f"dir{direction_deg:g}")
    else:  # a variant of the robot (the tests' aligned wheels), not recorded
        twin = Twin(context.configure(config), params)
    settled = steer_to(twin, direction_deg, STEER_TIMEOUT_S)
    e = twin.params.odometry.counts_per_m
    twin.hardware.drive.trapezoidal_move(twin.hardware.drive.read_command_position() + round(distance_m * e), ACCELERATION_REG,
                                MAX_VELOCITY_REG)
    pen, centres, headings, loads = [], [], [], []
    side = math.radians(direction_deg) - math.pi / 2  # the pen on the robot's right of its travel
    model, data = twin.experimenter.truth.model, twin.experimenter.truth.data
    bodies = [model.body(f"wheel_{k}").id for k in WHEELS]
    axles = [model.joint(f"wheel_{k}").id for k in WHEELS]
    tyres = [model.geom(f"wheel_contact_{k}").id for k in WHEELS]
    floor_geom = model.geom("floor").id

    def record(t: float) -> None:
        yaw = twin.experimenter.truth.yaw
        x, y = twin.experimenter.truth.xy
        pen.append((x + PEN_OFFSET_M * math.cos(yaw + side), y + PEN_OFFSET_M * math.sin(yaw + side)))
        centres.append([data.xpos[b, :2].copy() for b in bodies])
        travel = (math.cos(yaw + math.radians(direction_deg)), math.sin(yaw + math.radians(direction_deg)))
        heading = []
        for j in axles:  # the rolling direction: the axle turned a quarter turn clockwise about the vertical
            a = data.xaxis[j]
            h = np.array([a[1], -a[0]]) / math.hypot(a[0], a[1])
            heading.append(h if h @ travel >= 0 else -h)
        headings.append(heading)
        loads.append([tyre_normal_n(model, data, g, floor_geom) for g in tyres])

    twin.experimenter.every(0.05, record, "pen", phase_s=twin.time_s)
    twin.run_until(lambda: not twin.hardware.drive.read_status().profile_running, 60.0, poll_s=twin.chip_period_s)
    n = len(pen)
    middle = slice(max(2, n // 5), n - max(2, n // 5))  # between the fifths that set the path's direction
    slips = []
    for k in range(len(WHEELS)):
        c = np.array([row[k] for row in centres])
        h = np.array([row[k] for row in headings])
        steps = np.diff(c, axis=0)[middle]
        mid = h[:-1][middle] + h[1:][middle]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        forward = np.sum(steps * mid, axis=1).sum()
        left = np.sum(mid[:, 0] * steps[:, 1] - mid[:, 1] * steps[:, 0])
        slips.append(math.degrees(math.atan2(left, forward)))
    load = np.array(loads)[middle].mean(axis=0)
    return CurvatureRun(float(path_curvature_deg_per_m(np.array(pen))), [float(v) for v in load], slips, settled)


@dataclass
class CurvatureResult:
    wheel_direction_deg: list[float]
    curvature_deg_per_m: list[float]
    distance_m: float
    misalignment_deg: list[float]
    max_abs_curvature_deg_per_m: float  # the headline figure, for sweeps and summaries
    floor: str
    wheel_load_n: list[list[float]]  # per direction, per drive wheel (1, 2, 3): the mean normal load
    wheel_slip_deg: list[list[float]]  # per direction, per drive wheel: the slip angle (module docstring)
    static_wheel_load_n: float  # each drive wheel's share of the weight at rest
    unsettled_directions_deg: list[float]  # where the wheels had not settled before the drive (STEER_TIMEOUT_S)
    patch_load: str  # what the tyres' spin resistance follows (SimulationParams.patch_load)


def _correlation(a, b) -> float:
    """Pearson's r of two series (0 where either is constant)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    spread = a.std() * b.std()
    return float(((a - a.mean()) * (b - b.mean())).mean() / spread) if spread > 0 else 0.0


def _harmonics(series) -> tuple[float, float]:
    """The amplitudes of a series over evenly spaced directions at once and twice a turn."""
    spectrum = np.fft.rfft(np.asarray(series, dtype=float))
    n = len(series)
    return float(2 * abs(spectrum[1]) / n), float(2 * abs(spectrum[2]) / n)


def _follows(what: str, r: list[float]) -> str:
    """Which wheel's ``what`` the curvature follows, by the correlations ``r`` (one per wheel)."""
    k = int(np.argmax(np.abs(r)))
    each = ", ".join(f"wheel {w} {v:+.2f}" for w, v in zip(WHEELS, r))
    if abs(r[k]) < LOAD_SLIP_R:
        return f"follows no wheel's {what} (r: {each})"
    return f"follows wheel {WHEELS[k]}'s {what} {'closely' if abs(r[k]) > 0.9 else 'loosely'} (r: {each})"


def mechanisms(r: CurvatureResult) -> list[str]:
    """What the numbers say about which mechanism makes which part of the curvature."""
    c = np.asarray(r.curvature_deg_per_m)
    loads, slips = np.asarray(r.wheel_load_n), np.asarray(r.wheel_slip_deg)
    lines = [f"Over the {len(c)} directions the curvature's mean is {c.mean():+.2f} degrees per metre (the part common to "
             f"every direction) and it varies by "
             f"{c.max() - c.min():.2f} degrees per metre from {c.min():+.2f} to {c.max():+.2f} (the direction-dependent part)."]
    if len(c) < 3:
        return lines
    load_r = [_correlation(c, loads[:, k]) for k in range(len(WHEELS))]
    slip_r = [_correlation(c, slips[:, k]) for k in range(len(WHEELS))]
    k_load = int(np.argmax(np.abs(load_r)))
    k_slip = int(np.argmax(np.abs(slip_r)))
    lines.append("Each wheel's load follows where the offset wheels sit under the robot: " + "; ".join(
        f"wheel {w} {loads[:, k].min():.1f} to {loads[:, k].max():.1f} N" for k, w in enumerate(WHEELS)) +
        f" (each {r.static_wheel_load_n:.1f} N at rest); their slip angles " + "; ".join(
        f"wheel {w} {slips[:, k].min():+.3f} to {slips[:, k].max():+.3f} degrees" for k, w in enumerate(WHEELS)) + ".")
    lines.append(f"The direction-dependent part {_follows('load', load_r)}, and {_follows('slip', slip_r)}.")
    if len(c) >= 8:  # the directions are evenly spaced round the circle; at 8 the second harmonic is resolved
        def turns(series) -> str:
            once, twice = _harmonics(series)
            return "once" if once >= twice else "twice"

        lines.append(f"Round the circle the curvature swings {turns(c)} a turn of the wheels (amplitudes "
                     f"{'/'.join(f'{v:.2f}' for v in _harmonics(c))} deg/m once/twice); the loads "
                     + ", ".join(f"wheel {w} {turns(loads[:, k])}" for k, w in enumerate(WHEELS)) + "; the slip angles "
                     + ", ".join(f"wheel {w} {turns(slips[:, k])}" for k, w in enumerate(WHEELS)) + ".")
    apart = np.abs(slips - slips.mean(axis=1, keepdims=True))  # how far each wheel slips from the three's mean
    pooled = _correlation(loads.ravel(), apart.ravel())
    if pooled < -LOAD_SLIP_R:
        how = "the lighter a wheel's load, the further its slip departs from the others'"
    elif pooled > LOAD_SLIP_R:
        how = "the heavier a wheel's load, the further its slip departs from the others'"
    else:
        how = "how far a wheel's slip departs from the others' does not follow its load"
    lines.append(f"Over every wheel and direction {how} (r = {pooled:+.2f}).")
    return lines


def _unsettled(r: CurvatureResult) -> str:
    if not r.unsettled_directions_deg:
        return ""
    return (" The wheels had not settled at " + ", ".join(f"{d:g}" for d in r.unsettled_directions_deg) +
            f" degrees within {STEER_TIMEOUT_S:g} s before the drive began: those rows include the turn's gyration.")


def section(r: CurvatureResult) -> list[str]:
    rows = ["| wheel direction | curvature (deg/m) | load 1, 2, 3 (N) | slip angle 1, 2, 3 (deg) |",
            "| --- | --- | --- | --- |"]
    for d, c, load, slip in zip(r.wheel_direction_deg, r.curvature_deg_per_m, r.wheel_load_n, r.wheel_slip_deg):
        rows.append(f"| {d:.1f} | {c:+.2f} | {', '.join(f'{v:.1f}' for v in load)} | "
                    f"{', '.join(f'{v:+.3f}' for v in slip)} |")
    misalignment = ", ".join(f"{m:g}" for m in r.misalignment_deg[1:])
    name = "curvature" if r.floor == "tile" else f"curvature-{r.floor}"
    spin = "each tyre's contact load" if r.patch_load == "contact" else "each tyre's load at rest"
    return rows + ["", f"On the {r.floor}, the tyres' spin resistance following {spin}. A prediction: it arises from the misalignment ({misalignment} degrees as measured, §7.2d), the elastic "
                   "steering belt and the offset wheels' direction-dependent loads (with the wheels aligned it falls "
                   "below 0.1 degree per metre, tests/test_mechanism.py). The spec restates no numbers of Fig 7.5 to "
                   "set beside it; compare the plot with the figure. Beside the curvature, each drive wheel's mean "
                   "normal load and its slip angle (the angle from the wheel's heading to the direction its centre "
                   "travels, + to the left) over the path's steady middle." + _unsettled(r), ""] + mechanisms(r) + [
                   "", f"![curvature]({name}/curvature.png)"]


COMPARISONS = (
    Comparison("7.2d curvature", "varies with wheel direction (Fig 7.5)",
               lambda g: f"{min(g('curvature_deg_per_m')):+.1f} to {max(g('curvature_deg_per_m')):+.1f} degrees per metre "
                         "round the circle",
               band=(("largest magnitude", ("max_abs_curvature_deg_per_m",), lambda x: f"{x:.1f} degrees per metre"),)),
)


@SUITE.add("curvature", chapter=7, place="7.2d", title="§7.2d Path curvature against wheel direction (Fig 7.5)",
           summary="§7.2d Fig 7.5: path curvature against wheel direction, 16 directions, 1 m",
           full={"directions": DIRECTIONS, "distance_m": DISTANCE_M}, quick={"directions": 4, "distance_m": 0.3},
           report=section, variant={"floor": "tile"}, comparisons=COMPARISONS)
def run(context: ExperimentContext, directions: int, distance_m: float, floor: str) -> CurvatureResult:
    distance = distance_m
    directions = [360.0 * k / directions for k in range(directions)]
    runs = [drive_once(context, direction, distance, floor=floor) for direction in directions]
    curvature = [run.curvature_deg_per_m for run in runs]
    result = CurvatureResult(directions, curvature, distance, list(context.params.steering.misalignment_deg),
                             max(abs(c) for c in curvature), floor, [run.wheel_load_n for run in runs],
                             [run.wheel_slip_deg for run in runs], static_wheel_load_n(context.params),
                             [d for d, run in zip(directions, runs) if not run.steering_settled],
                             context.params.simulation.patch_load)
    _plot(context.out_dir / "curvature.png", result)
    return result


SUITE.add("curvature-carpet", chapter=7, place="7.2d", title="§7.2d Path curvature against wheel direction on carpet",
          summary="§7.2d on the carpet: path curvature against wheel direction (a prediction)",
          full={"directions": DIRECTIONS, "distance_m": DISTANCE_M}, quick={"directions": 4, "distance_m": 0.3},
          report=section, variant={"floor": "carpet"})(run)


def _plot(path, r: CurvatureResult) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (curve, load, slip) = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
    directions = r.wheel_direction_deg
    curve.plot(directions, r.curvature_deg_per_m, "o-", color="k")
    curve.axhline(0, color="0.6", lw=0.8)
    curve.set_ylabel("curvature (deg/m, + anticlockwise)")
    curve.set_title(f"Path curvature against wheel direction, {r.floor} (compare Fig 7.5)")
    loads, slips = np.asarray(r.wheel_load_n), np.asarray(r.wheel_slip_deg)
    for k, w in enumerate(WHEELS):
        load.plot(directions, loads[:, k], "o-", label=f"wheel {w}")
        slip.plot(directions, slips[:, k], "o-", label=f"wheel {w}")
    load.axhline(r.static_wheel_load_n, color="0.6", lw=0.8, ls="--", label="at rest")
    load.set_ylabel("mean normal load (N)")
    load.legend(fontsize=8, ncol=4)
    slip.axhline(0, color="0.6", lw=0.8)
    slip.set_ylabel("slip angle (deg, + left of heading)")
    slip.set_xlabel("wheel direction (degrees)")
    slip.set_xlim(0, 360)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
