"""§7.2b, Fig 7.3: the wheels turned through 180 degrees by the steering stepper while the drive
controller holds its position, cases 1, 2 and 3, on the smooth floor as the thesis ran it, on
office tile and on the carpet, the high-friction floor of its "background" (the wheels pinned
to the floor, the frame gyrating about them, the loop driving them round under it). Beside the
cases, per floor, the same turn with the drive loop off: the drive chip put in Init/Idle through
the host's driver (:meth:`controllers.host_api.MotionController.idle`), a zero motor command,
so the coasting bridge leaves the motor unpowered (controllers/motors.py), the reference of
what the floor alone does to the frame.

What discriminates the cases is whether the drive moves at all: the chip's error must exceed
its case's dead band (the gearbox's breakaway friction over the compensator's DC gain,
controllers/design.friction_dead_band_m) before the motor breaks the gearbox free.

Recorded per run, every chip sample (the traces: ``turn_traces.csv``, the plot, and each run's
Rerun recording under ``/signals/turn/``): the frame's yaw (ground truth), the odometry wheel's
excursion (its encoder's counts at the chip, and its rolled distance, ground truth), the drive
motor's angle (the gearbox's output shaft), the chip's motor command and position error, the
wheels' steering angle and the least normal load of the four tyres. The result keeps their
figures (largest and final error, dead band, drive shaft and motor turned, frame yaw, the
odometry's excursion, the least tyre load), and the two moments that decide whether the frame
can gyrate: the largest net torque the tyres' contact patches put on the robot (the stepper's
reaction on the frame, in the end) and the moment the tyres' sliding grip can hold against it
about the frame's centre (each drive wheel's mu N at the steering axes' circle, at the loads of
the turn's start), so that the report can say in physics terms what the twin predicts.

Beside them, per floor, the loop-off turn again with MuJoCo's default frictional impedance
(``contact_impratio`` 1, the model's is 100, model/params.py): the soft friction then creeps
under a sustained side load however far below mu N, and the frame turns by that creep; the
comparison shows how much of a frame's turn is the contact solver's and not the floor's.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.design import friction_dead_band_m
from experiments.common import tyre_loads_n
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.registry import SUITE
from model.scene import PATCH_TYRES
from twin.runtime import Twin, TwinConfig

TURN_DEG = 180.0  # §7.2b
CASES = ("1", "2", "3")
FLOORS = ("smooth", "tile", "carpet")  # §7.2b's smooth floor, the reference tile, its high-friction background
LOOP_OFF = "off"  # the runs' label with the drive loop off
CREEPING_IMPRATIO = 1.0  # MuJoCo's default frictional impedance: the comparison run's (module docstring)
RESOLVED_PIVOT_MM = 1.0  # a frame turn that would move the centre less than this about a wheel tells no pivot
SETTLE_S = 0.2  # the twin at rest on its wheels before the turn
TRACE_DECIMATION = 5  # every 5th chip sample (10 ms) in turn_traces.csv
TRACES = ("frame_yaw_deg", "frame_shift_mm", "odometry_counts", "odometry_mm", "drive_motor_deg", "drive_shaft_deg",
          "motor_command", "error_counts", "steering_deg", "least_wheel_load_n", "odometry_load_n")


@dataclass
class TurnCase:
    """One run's figures: excursions are the largest distance from the value at the turn's
    start during the record; angles in degrees."""

    max_abs_error_counts: int
    final_abs_error_counts: int
    steering_turned_deg: float  # the wheels' angle to the frame at the end (wheel 1)
    drive_shaft_turned_deg: float  # drive shaft 1's excursion
    drive_motor_turned_deg: float  # the drive motor's (gearbox output shaft's) excursion
    max_abs_motor_command: int  # the chip's largest motor command (counts, 100 = full duty)
    frame_yaw_deg: float  # the chassis's heading's excursion
    final_frame_yaw_deg: float  # the heading's change at the end, signed (anticlockwise positive)
    frame_shift_mm: float  # the chassis centre's excursion over the floor (what it gyrates about)
    end_yaw_rate_deg_s: float  # the heading's mean rate over the record's last second
    odometry_counts: int  # the odometry encoder's excursion, as the chip counts it
    odometry_mm: float  # the odometry wheel's rolled distance's excursion (ground truth)
    least_wheel_load_n: float  # the least normal load of any drive wheel during the record
    least_odometry_load_n: float  # the odometry wheel's least normal load (its spring's)
    dead_band_counts: float | None  # the case's dead band; None with the loop off
    peak_patch_torque_nm: float  # the largest net torque of the four patches on the robot, about the vertical
    lateral_grip_nm: float  # the drive wheels' sliding grip's moment about the centre (mu N R, the start's loads)


@dataclass
class TurnTestResult:
    cases: dict[str, dict[str, TurnCase]]  # floor -> case -> figures, the loop holding
    loop_off: dict[str, TurnCase]  # floor -> figures with the drive loop off (motor unpowered)
    creeping: dict[str, TurnCase]  # floor -> the loop-off turn at MuJoCo's default impedance (impratio 1)
    turn_deg: float
    backlash_deg: float  # the drive train's play at the drive shafts (model/params.py)
    steering_axis_radius_m: float  # the steering axes' circle, near the wheels' contacts (model/params.py)


def _moved(v: TurnCase, backlash_deg: float) -> bool:
    """Whether the drive motor moved beyond the play of the train (it broke the gearbox free)."""
    return v.drive_motor_turned_deg > backlash_deg


def _row(floor: str, label: str, v: TurnCase) -> str:
    dead = "-" if v.dead_band_counts is None else f"{v.dead_band_counts:.0f}"
    return (f"| {floor} | {label} | {v.steering_turned_deg:.0f} deg | {v.frame_yaw_deg:.2f} deg "
            f"({v.final_frame_yaw_deg:+.2f}) | {v.odometry_counts} ({v.odometry_mm:.2f} mm) | "
            f"{v.drive_motor_turned_deg:.2f} deg | {v.max_abs_motor_command} | {v.max_abs_error_counts} / "
            f"{v.final_abs_error_counts} | {dead} | {v.least_wheel_load_n:.1f} / {v.least_odometry_load_n:.1f} N |")


def _floor_text(r: TurnTestResult, floor: str) -> str:
    """What the twin predicts on ``floor``, the branches chosen by the run's figures."""
    cases, off = r.cases[floor], r.loop_off[floor]
    turned = min(v.steering_turned_deg for v in (*cases.values(), off))
    pivot_mm = 1000 * r.steering_axis_radius_m * math.radians(off.frame_yaw_deg)
    parts = [f"**{floor}**: with the drive loop off the frame yaws by up to {off.frame_yaw_deg:.2f} degrees."]
    if pivot_mm < RESOLVED_PIVOT_MM:
        parts.append(f"It barely turns, too little to tell what about (about a wheel's contact its centre would move "
                     f"{pivot_mm:.2f} mm); its centre moves {off.frame_shift_mm:.2f} mm and the odometry wheel is "
                     f"dragged {off.odometry_counts} counts ({off.odometry_mm:.2f} mm).")
    elif off.frame_shift_mm < pivot_mm / 2:
        parts.append(f"It turns about its centre (which moves {off.frame_shift_mm:.2f} mm; about a wheel's contact "
                     f"it would move {pivot_mm:.1f} mm), so the central odometry wheel is dragged only "
                     f"{off.odometry_counts} counts ({off.odometry_mm:.2f} mm).")
    else:
        parts.append(f"Its centre moves {off.frame_shift_mm:.2f} mm (about a wheel's contact it would move "
                     f"{pivot_mm:.1f} mm) and drags the odometry wheel {off.odometry_counts} counts "
                     f"({off.odometry_mm:.2f} mm).")
    if turned < r.turn_deg - 1.0:
        parts.append(f"The stepper does not finish the turn in the record: the wheels reach only {turned:.0f} of "
                     f"{r.turn_deg:.0f} degrees.")
    if abs(off.end_yaw_rate_deg_s) > 0.01:
        parts.append(f"At the record's end the frame still turns {off.end_yaw_rate_deg_s:+.2f} degrees a second"
                     + (", the stepper holding the turned wheels against their patches' twist."
                        if turned >= r.turn_deg - 1.0 else ", the stepper still pushing the wheels round."))
    moving = [c for c, v in cases.items() if _moved(v, r.backlash_deg)]
    if moving:
        parts.append(f"The error breaks the gearbox free in case{'s' if len(moving) > 1 else ''} "
                     f"{', '.join(moving)}: the motor turns "
                     + ", ".join(f"{cases[c].drive_motor_turned_deg:.1f} degrees (case {c})" for c in moving) + ".")
    else:
        worst = max(v.max_abs_error_counts for v in cases.values())
        narrowest = min(v.dead_band_counts for v in cases.values())
        commands = " / ".join(str(v.max_abs_motor_command) for v in cases.values())
        parts.append(f"No case moves the motor: the chip's error reaches at most {worst} counts, inside every case's "
                     f"dead band (at least {narrowest:.0f} counts: the gearbox's breakaway friction over the "
                     f"compensator's DC gain); the motor commands reach {commands} (cases "
                     f"{' / '.join(cases)}), and the gearbox holds the drive shafts as it does unpowered, the motor "
                     f"turning at most {max(v.drive_motor_turned_deg for v in cases.values()):.2f} degrees.")
    yaws = [v.frame_yaw_deg for v in cases.values()]
    spread = max(abs(y - off.frame_yaw_deg) for y in yaws)
    if spread <= max(0.05 * off.frame_yaw_deg, 0.01):
        parts.append(f"The three cases turn the frame as the unpowered drive does (within {spread:.3f} degrees): what "
                     "the frame does is the floor's and the stepper's, not the loop's.")
    else:
        least = min(cases, key=lambda c: cases[c].frame_yaw_deg)
        parts.append("The loop changes the frame's yaw: " + ", ".join(f"{v.frame_yaw_deg:.2f}" for v in cases.values())
                     + f" degrees (cases {' / '.join(cases)}) against {off.frame_yaw_deg:.2f} unpowered; case "
                     f"{least} holds the frame best.")
    return " ".join(parts)


def _grip_text(r: TurnTestResult, floors: list[str]) -> str:
    """The moments that decide whether the frame can gyrate, per floor."""
    pairs = ", ".join(f"{r.loop_off[f].peak_patch_torque_nm:.3f} against {r.loop_off[f].lateral_grip_nm:.2f} N m "
                      f"({f})" for f in floors)
    held = all(r.loop_off[f].peak_patch_torque_nm < r.loop_off[f].lateral_grip_nm for f in floors)
    return ("The moments (loop off): the largest net torque the tyres' patches put on the robot against the "
            f"moment the drive wheels' sliding grip holds about the centre: {pairs}. "
            + ("On every floor the grip holds several times what the patches can put on the frame, so the frame "
               "turns only as far as the contacts yield without sliding." if held else
               "On a floor where the patches' torque passes the grip the frame must slide round."))


def _creep_text(r: TurnTestResult, floors: list[str]) -> str:
    """How much of the frame's turn the contact solver's creep makes (the comparison runs)."""
    pairs = ", ".join(f"{r.creeping[f].frame_yaw_deg:.2f} against {r.loop_off[f].frame_yaw_deg:.3f} degrees ({f})"
                      for f in floors)
    return (f"With MuJoCo's default frictional impedance (impratio {CREEPING_IMPRATIO:g}, the loop off) the frame "
            f"turns {pairs} at the model's: a soft friction creeps under the stepper's reaction however far below "
            "mu N, and that creep, not the floor, would make the turn; the model's friction is stiff enough that "
            "it no longer does (model/params.py, SimulationParams.contact_impratio).")


def section(r: TurnTestResult) -> list[str]:
    rows = ["| floor | run | wheels turned | frame yaw (final) | odometry excursion, counts (truth) | "
            "drive motor turned | largest motor command | error max / final (counts) | dead band (counts) | "
            "least load, drive wheels / odometry wheel |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    floors = sorted(r.cases, key=lambda f: FLOORS.index(f) if f in FLOORS else len(FLOORS))
    for floor in floors:
        for case, v in r.cases[floor].items():
            rows.append(_row(floor, f"case {case}", v))
        rows.append(_row(floor, "loop off", r.loop_off[floor]))
        rows.append(_row(floor, f"loop off, impratio {CREEPING_IMPRATIO:g}", r.creeping[floor]))
    runs = [v for cases in r.cases.values() for v in cases.values()] + list(r.loop_off.values())
    least = min(min(v.least_wheel_load_n, v.least_odometry_load_n) for v in runs)
    loads = (f"Every tyre keeps the floor through every turn: the least normal load of a drive wheel in any run is "
             f"{min(v.least_wheel_load_n for v in runs):.1f} N, of the odometry wheel "
             f"{min(v.least_odometry_load_n for v in runs):.1f} N." if least > 0 else
             f"A tyre leaves the floor during a turn (its normal load falls to {least:.1f} N).")
    texts = [line for floor in floors for line in (_floor_text(r, floor), "")]
    return rows + ["", *texts, _grip_text(r, floors), "", _creep_text(r, floors), "", loads, "",
                   "![turn test](turn-test/turn_test.png)", "",
                   "The traces, every 10 ms: `turn-test/turn_traces.csv`; in each run's Rerun recording under "
                   "`/signals/turn/`."]


def _loop_off_words(g) -> str:
    """§7.2b with the drive loop off: what the floor does to the frame, against a creeping contact."""
    off = lambda floor, name: g(f"loop_off.{floor}.{name}")  # noqa: E731
    turn = g("turn_deg")
    short = [(floor, min(off(floor, "steering_turned_deg"),
                         *(g(f"cases.{floor}.{c}.steering_turned_deg") for c in CASES))) for floor in FLOORS]
    yaws = " / ".join(f"{off(floor, 'frame_yaw_deg'):.2f}" for floor in FLOORS)
    dragged = " / ".join(str(off(floor, "odometry_counts")) for floor in FLOORS)
    words = (f"frame yaw {yaws} degrees ({' / '.join(FLOORS)}); the odometry wheel dragged {dragged} counts"
             + "".join(f"; on {floor} the wheels turn only {turned:.0f} of {turn:.0f} degrees in the record"
                       for floor, turned in short if turned < turn - 1.0))
    torque = " / ".join(f"{off(floor, 'peak_patch_torque_nm'):.2f}" for floor in FLOORS)
    grip = " / ".join(f"{off(floor, 'lateral_grip_nm'):.1f}" for floor in FLOORS)
    creep = " / ".join(f"{g(f'creeping.{floor}.frame_yaw_deg'):.2f}" for floor in FLOORS)
    pinned = max(off(floor, "frame_yaw_deg") for floor in FLOORS) >= 0.5
    return words + (f"; the patches put at most {torque} N m on the frame against the tyres' grip of {grip} N m; "
                    f"a creeping contact (MuJoCo's default impedance) would turn it {creep} degrees"
                    + ("" if pinned else " (**differs**: the grip holds the frame)"))


def _loop_on_words(g) -> str:
    """§7.2b with the loop holding, cases 1-3: the errors against the dead bands, the motor, the frame."""
    case = lambda floor, c, name: g(f"cases.{floor}.{c}.{name}")  # noqa: E731
    runs = [(floor, c) for floor in FLOORS for c in CASES]
    errors = " and ".join(" / ".join(str(case(floor, c, "max_abs_error_counts")) for c in CASES) for floor in FLOORS)
    inside = all(case(floor, c, "max_abs_error_counts") < case(floor, c, "dead_band_counts") for floor, c in runs)
    motor = max(case(floor, c, "drive_motor_turned_deg") for floor, c in runs)
    alike = all(abs(case(floor, c, "frame_yaw_deg") - g(f"loop_off.{floor}.frame_yaw_deg"))
                <= max(0.05 * g(f"loop_off.{floor}.frame_yaw_deg"), 0.01) for floor, c in runs)
    return (f"error at most {errors} counts (cases 1 / 2 / 3; {' / '.join(FLOORS)}), "
            + ("inside" if inside else "beyond") + " the dead bands; the drive motor turns at most "
            f"{motor:.2f} degrees: " + ("a case moves the motor" if motor > g("backlash_deg") else "no case moves the motor")
            + ("; the frame yaws as with the loop off (**alike**)" if alike
               else "; the cases' frame yaws differ from the loop off's"))


def _counts(x: float) -> str:
    return f"{x:.0f}"


COMPARISONS = (
    Comparison("7.2b turn test, drive loop off", "on a high-friction floor the wheels pin and the frame gyrates",
               _loop_off_words, band=(("frame yaw", tuple(f"loop_off.{floor}.frame_yaw_deg" for floor in FLOORS),
                                       lambda x: f"{x:.2f} degrees"),)),
    Comparison("7.2b turn test, cases 1 / 2 / 3", "the loop holds the frame if fast enough", _loop_on_words,
               band=tuple((f"{floor}: at most", tuple(f"cases.{floor}.{c}.max_abs_error_counts" for c in CASES), _counts)
                          for floor in FLOORS)),
)


@SUITE.add("turn-test", chapter=7, place="7.2b", title="§7.2b Holding position during a turn on the spot (Fig 7.3)",
           summary="§7.2b Fig 7.3: wheels turned 180 degrees while the drive holds (cases 1, 2, 3) and with it "
                   "unpowered, on smooth, tile and carpet",
           full={"record_s": 4.5}, quick={"record_s": 4.5}, report=section,  # the tile's turn takes 3 s
           comparisons=COMPARISONS)
def run(context: ExperimentContext, record_s: float) -> TurnTestResult:
    cases: dict[str, dict[str, TurnCase]] = {}
    loop_off: dict[str, TurnCase] = {}
    traces: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for floor in FLOORS:
        cases[floor] = {}
        for case in (*CASES, LOOP_OFF):
            figures, traces[(floor, case)] = turn_once(context, floor, case, record_s)
            if case == LOOP_OFF:
                loop_off[floor] = figures
            else:
                cases[floor][case] = figures
    creeping = {floor: turn_once(context, floor, LOOP_OFF, record_s, creeping=True)[0] for floor in FLOORS}
    _write_traces(context.out_dir / "turn_traces.csv", traces)
    _plot(context.out_dir / "turn_test.png", traces)
    return TurnTestResult(cases, loop_off, creeping, TURN_DEG, context.params.drive.backlash_deg,
                          context.params.wheel.triangle_radius_m)


def turn_once(context: ExperimentContext, floor: str, case: str, record_s: float, creeping: bool = False):
    """One turn on ``floor`` with the drive holding in ``case``, or the loop off (LOOP_OFF):
    its figures and its traces. ``creeping``: at MuJoCo's default frictional impedance, a
    comparison run (not recorded)."""
    loop_on = case != LOOP_OFF
    label = f"{floor}_case{case}" if loop_on else f"{floor}_loop_off"
    config = TwinConfig(arena="open", floor=floor)  # the loop off: the chip's case is idle
    config = dataclasses.replace(config, drive_case=case) if loop_on else config
    if creeping:
        soft = context.params.with_changes(simulation={"contact_impratio": CREEPING_IMPRATIO})
        twin = Twin(context.configure(config), soft)
    else:
        twin = context.make_twin(config, label)
    twin.run_for(SETTLE_S)
    if not loop_on:
        twin.hardware.drive.idle()  # the experimenter unpowers the drive: Init/Idle, motor command zero
    m, p = twin.experimenter.truth.model, twin.params
    address = {name: int(m.joint(name).qposadr[0]) for name in ("drive_shaft_1", "drive_motor", "odometry_wheel",
                                                                  "steer_1")}
    tyres = [m.geom(geom).id for geom, _, _ in PATCH_TYRES]  # the drive wheels, then the odometry wheel
    start = {name: float(twin.experimenter.truth.data.qpos[a]) for name, a in address.items()}
    yaw0, xy0, count0 = twin.experimenter.truth.yaw, twin.experimenter.truth.xy, twin.hardware.drive_chip.actual_position
    radius_mm = 1000 * p.odometry.rolling_radius_m
    force = np.zeros(6)
    samples: dict[str, list[float]] = {name: [] for name in ("time_s", *TRACES)}
    chip = twin.hardware.drive_chip
    patch_torque = [0.0]
    # the drive wheels' sliding grip at the turn's start, on the twin's own floor (a run's override
    # may change it), its lever the steering axes' circle
    loads = tyre_loads_n(twin, tyres, force)[:-1]
    grip = twin.experimenter.floor.friction[0] * float(loads.sum()) * p.wheel.triangle_radius_m

    def watch(t: float) -> None:  # just after the chips' own sample at the same instant
        q = twin.experimenter.truth.data.qpos
        samples["time_s"].append(t - t0)
        samples["motor_command"].append(chip.motor_command)
        samples["error_counts"].append(chip.command - chip.actual_position)
        samples["frame_yaw_deg"].append(math.degrees(math.remainder(twin.experimenter.truth.yaw - yaw0, 2 * math.pi)))
        samples["frame_shift_mm"].append(1000 * float(np.hypot(*(twin.experimenter.truth.xy - xy0))))
        samples["odometry_counts"].append(chip.actual_position - count0)
        samples["odometry_mm"].append(radius_mm * (q[address["odometry_wheel"]] - start["odometry_wheel"]))
        samples["drive_motor_deg"].append(math.degrees(q[address["drive_motor"]] - start["drive_motor"]))
        samples["drive_shaft_deg"].append(math.degrees(q[address["drive_shaft_1"]] - start["drive_shaft_1"]))
        samples["steering_deg"].append(math.degrees(q[address["steer_1"]]))
        loads = tyre_loads_n(twin, tyres, force)
        patch_torque[0] = max(patch_torque[0], abs(float(twin.experimenter.truth.patch_torque_nm.sum())))
        samples["least_wheel_load_n"].append(float(loads[:-1].min()))
        samples["odometry_load_n"].append(float(loads[-1]))

    t0 = twin.time_s
    twin.experimenter.every(twin.chip_period_s, watch, "turn.watch", phase_s=t0)
    twin.hardware.steering.move_to(twin.hardware.steer_chip.command + round(TURN_DEG * p.steering.counts_per_wheel_degree))
    twin.run_for(record_s)
    trace = {name: np.asarray(values, dtype=float) for name, values in samples.items()}
    context.record_series(twin, "turn", t0 + trace["time_s"], {name: trace[name] for name in TRACES})
    peak = lambda name: float(np.abs(trace[name]).max())  # noqa: E731
    figures = TurnCase(
        max_abs_error_counts=int(peak("error_counts")), final_abs_error_counts=int(abs(trace["error_counts"][-1])),
        steering_turned_deg=float(trace["steering_deg"][-1]), drive_shaft_turned_deg=peak("drive_shaft_deg"),
        drive_motor_turned_deg=peak("drive_motor_deg"), max_abs_motor_command=int(peak("motor_command")),
        frame_yaw_deg=peak("frame_yaw_deg"), final_frame_yaw_deg=float(trace["frame_yaw_deg"][-1]),
        frame_shift_mm=peak("frame_shift_mm"), end_yaw_rate_deg_s=_end_rate(trace["time_s"], trace["frame_yaw_deg"]),
        odometry_counts=int(peak("odometry_counts")), odometry_mm=peak("odometry_mm"),
        least_wheel_load_n=float(trace["least_wheel_load_n"].min()),
        least_odometry_load_n=float(trace["odometry_load_n"].min()),
        dead_band_counts=float(friction_dead_band_m(case, p) * p.odometry.counts_per_m) if loop_on else None,
        peak_patch_torque_nm=patch_torque[0], lateral_grip_nm=grip)
    return figures, trace


def _end_rate(t: np.ndarray, values: np.ndarray, span_s: float = 1.0) -> float:
    """The mean rate of ``values`` over the last ``span_s`` of the record (per second)."""
    first = int(np.searchsorted(t, t[-1] - span_s))
    return float((values[-1] - values[first]) / max(t[-1] - t[first], 1e-9))


def _run_label(case: str) -> str:
    return "loop off" if case == LOOP_OFF else f"case {case}"


def _write_traces(path: Path, traces: dict[tuple[str, str], dict[str, np.ndarray]]) -> None:
    """Every run's traces, every TRACE_DECIMATION-th chip sample, one row per sample."""
    with path.open("w", newline="") as table:
        rows = csv.writer(table)
        rows.writerow(("floor", "run", "time_s", *TRACES))
        for (floor, case), trace in traces.items():
            for i in range(0, len(trace["time_s"]), TRACE_DECIMATION):
                rows.writerow((floor, _run_label(case), f"{trace['time_s'][i]:.6f}",
                               *(f"{trace[name][i]:.6g}" for name in TRACES)))


_PANELS = (("frame_yaw_deg", "frame yaw (deg)"), ("odometry_counts", "odometry excursion (counts)"),
           ("drive_motor_deg", "drive motor angle (deg)"), ("motor_command", "drive motor command"),
           ("error_counts", "drive position error (counts)"), ("steering_deg", "wheels' steering angle (deg)"))


def _plot(path: Path, traces: dict[tuple[str, str], dict[str, np.ndarray]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(FLOORS), len(_PANELS), figsize=(3.2 * len(_PANELS), 2.6 * len(FLOORS)),
                             sharex=True, squeeze=False)
    for row, floor in enumerate(FLOORS):
        for column, (name, title) in enumerate(_PANELS):
            ax = axes[row][column]
            for case in (*CASES, LOOP_OFF):
                trace = traces[(floor, case)]
                style = {"color": "black", "linestyle": "--"} if case == LOOP_OFF else {}
                ax.plot(trace["time_s"], trace[name], label=_run_label(case), lw=1.0, **style)
            if row == 0:
                ax.set_title(title, fontsize=9)
            if column == 0:
                ax.set_ylabel(f"{floor} floor")
            if row == len(FLOORS) - 1:
                ax.set_xlabel("time (s)")
            ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7)
    fig.suptitle("The wheels turned 180 degrees while the drive holds, and with it unpowered (compare Fig 7.3)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
