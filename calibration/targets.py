"""Calibration: the model's unknown physical parameters fitted, once, to the calibration targets
the spec names (experiments.md, sensors.md), and how far every target is from its figure.

Fitted here (the results go into model/fitted.json with `twin calibrate --write`, the intervals
into RESULTS.md with `--results`):
* the drive motor's back-EMF constant and armature resistance, to the plant identified on the
  robot: 30 cm/s at 12 V (K_MV = 0.025 m/(V s)) and T_M = 0.15 s (§7.2), measured on the whole
  twin (every inertia, contact and belt of the model), open loop at full PWM;
* the drive gearbox's friction, its sliding level and its breakaway (static) ratio, to the case-1
  step as the spec's calibration target gives it (§7.2a: 24% overshoot, rise 0.48 s, first peak
  0.64 s, the final value short of the command: "static friction and backlash"), fitted with K
  and R (the friction slows the plant), so that the step and the plant are met together: four
  bounded unknowns, six residuals, on mujoco.sysid's least squares (calibration/identify.py),
  with their intervals and what the targets do not determine (RESULTS.md). The rise and the
  first peak are residuals since this session: with the overshoot and the final value alone two
  regions met every target (F_c near 0.14 and 0.25 N m); the spec names all three times as the
  target, and they tell the regions apart;
* the office tile's spin (scrub) coefficient, to the 57 mNm the steering stepper needs on tile
  (§6.3), measured as the stepper's mean torque through the steady part of a turn and back.

Checked, not fitted (their figures are the model's predictions): t_p - t_r (the difference of
two fitted times), the sonar's accuracy and minimum ranges (sensors.md), the magnetometer's
counts and +/-2 degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from controllers.hctl1100 import Reg
from experiments.context import ExperimentContext
from experiments.registry import SUITE
from experiments.suite.magnetometer import calibrate_from_head_sweep
from experiments.suite.sonar_accuracy import mean_range_to_wall
from experiments.suite.step_response import StepFigures, measure_step
from model import thesis
from model.arenas import FLOOR_TYPES, FloorType, with_tile_spin
from model.drive_motor import drive_motor_constants
from model.params import DEFAULT_PARAMS, RobotParams
from model.scene import load_scene
from calibration.identify import PROBE_RELATIVE_STEP, Fit, Unknown, least_squares, with_values
from twin.runtime import Twin, TwinConfig
from twin.sensors.sonar import SonarArray

TARGET_SPEED_M_S = thesis.DRIVE_SPEED_AT_12_V_M_S  # §7.2: about 30 cm/s at 12 V (K_MV = 0.025 m/(V s))
TARGET_T_M_S = thesis.DRIVE_TIME_CONSTANT_S  # §7.2
TARGET_STEERING_TORQUE_NM = thesis.STEERING_TORQUE_ON_TILE_NM  # §6.3: on office floor tile, at the motor
TARGET_CASE1_OVERSHOOT_PCT = thesis.STEP_CASE_1["overshoot_pct"]  # §7.2a, over the robot's final value
TARGET_CASE1_RISE_S = thesis.STEP_CASE_1["rise_time_0_100_s"]  # §7.2a, to the first crossing of the final value
TARGET_CASE1_PEAK_S = thesis.STEP_CASE_1["peak_time_s"]  # §7.2a
SPEED_TOLERANCE, T_M_TOLERANCE, OVERSHOOT_TOLERANCE, TORQUE_TOLERANCE = 0.01, 0.02, 0.10, 0.05  # relative
STEP_TIME_TOLERANCE = 0.10  # relative, of the case-1 rise and first peak (read off Fig 7.2)
# The case-1 final value is an inequality (short of the command, §7.2a): its residual is the
# encoder counts beyond the last count but one short of it (zero there and shorter), one count
# weighing as much as one tolerance of another target, so the fit keeps a count's margin.
FINAL_MARGIN_COUNTS = 1.5
_DERIVED = drive_motor_constants(DEFAULT_PARAMS.with_changes(drive={"back_emf_v_s_per_rad": None,
                                                                     "armature_resistance_ohm": None}))
# The drive's unknowns, bounded (calibration/identify.py); first guesses: K and R derived from T_M
# and K_MV without friction (model/drive_motor.py), a friction of a third of the motor's rated
# torque (0.3 N m, §6.3) and a breakaway of 1.5 times it. Bounds: physical ranges, not the answer.
# The breakaway ratio, a gear train's static over its kinetic friction, 1 to 2: 1.1-1.6 for
# lubricated steel gears, 2 for a dry, worn gearhead (CHOSEN). The targets do not see it (the
# identifiability table), and under a bound of 4 the fit came to rest at 3.8, a breakaway of 94%
# of the motor's stall torque, which a robot that starts on half its PWM could not have.
DRIVE_UNKNOWNS = (
    Unknown("drive.gearbox_friction_nm", 0.1, (0.0, 0.3), "N m", "gearbox sliding friction F_c"),
    Unknown("drive.gearbox_breakaway_ratio", 1.5, (1.0, 2.0), "", "gearbox breakaway ratio F_s / F_c"),
    Unknown("drive.back_emf_v_s_per_rad", _DERIVED.back_emf_v_s_per_rad, (1.0, 4.0), "V s/rad",
            "drive back-EMF constant K"),
    Unknown("drive.armature_resistance_ohm", _DERIVED.armature_resistance_ohm, (5.0, 60.0), "ohm",
            "drive armature resistance R"),
)
# Where a loop with static friction comes to rest jumps with every parameter, so the drive's
# least squares has several basins (calibration/RESULTS.md: the targets are met near F_c 0.14 and
# 0.25 N m): the fit runs from these starts (each a local least squares, on the engine when one
# is given) and keeps the lowest sum of squares. Where each start ends is sensitive to the rest
# of the model (the step's figures are quantised by counts and stick positions): RESULTS.md.
DRIVE_STARTS = ({}, {"drive.gearbox_friction_nm": 0.05, "drive.gearbox_breakaway_ratio": 1.5},
                {"drive.gearbox_friction_nm": 0.2, "drive.gearbox_breakaway_ratio": 1.2})
DRIVE_RESIDUALS = ("drive speed at 12 V", "T_M", "case-1 overshoot", "case-1 rise 0-100%", "case-1 first peak",
                   "case-1 final value (counts past the margin)")
SPIN_UNKNOWN = Unknown("floor.tile.spin_m", 0.0095, (0.001, 0.05), "m",  # first guess: the tyre issue's
                       "tile spin (scrub) coefficient")
# Held at their CHOSEN values (model/params.py); their identifiability is measured, not assumed.
# Each with its unit, what it is and its physical bounds (an interval is shown cut to them).
CHOSEN_DRIVE = (("drive.gearbox_stribeck_speed_rad_s", "rad/s", "gearbox Stribeck speed w_s", (0.0, math.inf)),
                ("drive.backlash_deg", "degree", "drive backlash", (0.0, math.inf)))
STEER_TURN_DEG = 90.0


@dataclass
class TargetResult:
    name: str
    target: float
    achieved: float | None
    unit: str
    tolerance: float  # relative, the tolerance claimed
    fitted: bool
    note: str = ""

    @property
    def relative_error(self) -> float | None:
        if self.achieved is None or self.target == 0:
            return None
        return (self.achieved - self.target) / self.target

    upper_bound: bool = False  # the figure is a bound ("+/-2 degrees"): met when achieved <= target
    band: tuple[float, float] | None = None  # the figure is a range ("10 cm, 7 cm at best"): met inside it

    @property
    def met(self) -> bool:
        if self.upper_bound:
            return self.achieved is not None and self.achieved <= self.target
        if self.band is not None:
            return self.achieved is not None and self.band[0] <= self.achieved <= self.band[1]
        e = self.relative_error
        return e is not None and abs(e) <= self.tolerance


def measure_plant(params: RobotParams) -> tuple[float, float]:
    """Open loop at full PWM on tile: the robot's steady speed (m/s) and its time to 63% of it."""
    twin = Twin(TwinConfig(floor="tile"), params)
    twin.run_for(0.1)
    twin.hardware.drive.idle()
    twin.hardware.drive_chip.write(Reg.MOTOR_COMMAND, 0x80 + 100)  # Init/Idle: the motor command port written directly
    x0 = twin.experimenter.truth.xy[0]
    trace = twin.experimenter.trace(1.2)
    times = trace.times_s
    xs = trace.x_m - x0
    t = np.asarray(times) - times[0]
    v = np.gradient(np.asarray(xs), t)
    v_ss = float(v[-150:].mean())
    return v_ss, float(t[np.argmax(v >= 0.632 * v_ss)])


def measure_case1_step(params: RobotParams) -> StepFigures:
    """The case-1 0.1 m step (§7.2a) on the twin, as long as the experiment records it: its
    figures, the rise to the first crossing of the final value (the thesis's own, RESULTS.md)."""
    context = ExperimentContext(out_dir=Path("."), rerun=False, progress=False, params=params)
    return measure_step(context, "1")


def run_tasks(tasks: dict, engine=None, progress: Callable[[int, int], None] | None = None) -> dict:
    """Independent measurements, on ``engine`` (experiments/engine.py) or here in turn (None);
    ``progress(done, total)`` after each."""
    total, done = len(tasks), [0]

    def tick(_outcome=None) -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    if engine is None:
        results = {}
        for key, task in tasks.items():
            results[key] = task()
            tick()
        return results
    return {outcome.key: outcome.result for outcome in engine.run(tasks, on_done=tick)}


def stops_short(step: StepFigures) -> bool:
    """The case-1 target's final value: at rest short of the command (§7.2a), not past it."""
    return 0.0 < step.final_value_m < thesis.STEP_CASE_1["step_m"]


def _or_record_end(time_s: float | None) -> float:
    """A step's time figure, or the record's end where the step has none (no peak, never at its
    final value: a far probe or trial can give such a step; it is as late as the record can say)."""
    return SUITE["step-response"].full["record_s"] if time_s is None else time_s


def drive_residuals(params: RobotParams, values: dict[str, float]) -> np.ndarray:
    """The drive's targets at ``values`` (the plant, then the case-1 step on the twin with its
    chips), each error in units of its tolerance; the final value's as FINAL_MARGIN_COUNTS says."""
    trial = with_values(params, values)
    speed, t_m = measure_plant(trial)
    step = measure_case1_step(trial)
    rise, peak = _or_record_end(step.rise_time_0_100_s), _or_record_end(step.peak_time_s)
    counts_per_m = trial.odometry.counts_per_m
    past = step.final_value_m * counts_per_m - (thesis.STEP_CASE_1["step_m"] * counts_per_m - FINAL_MARGIN_COUNTS)
    return np.array([(speed - TARGET_SPEED_M_S) / (SPEED_TOLERANCE * TARGET_SPEED_M_S),
                     (t_m - TARGET_T_M_S) / (T_M_TOLERANCE * TARGET_T_M_S),
                     (step.overshoot_pct - TARGET_CASE1_OVERSHOOT_PCT) / (OVERSHOOT_TOLERANCE * TARGET_CASE1_OVERSHOOT_PCT),
                     (rise - TARGET_CASE1_RISE_S) / (STEP_TIME_TOLERANCE * TARGET_CASE1_RISE_S),
                     (peak - TARGET_CASE1_PEAK_S) / (STEP_TIME_TOLERANCE * TARGET_CASE1_PEAK_S),
                     max(0.0, past)])



def fit_drive(params: RobotParams, start: dict[str, float] | None = None) -> Fit:
    """The drive's four unknowns (DRIVE_UNKNOWNS) fitted together to the plant and the case-1
    step (calibration/identify.py), from their first guesses or ``start``; the fit's ``extra``
    holds the Jacobian columns of the CHOSEN drive parameters at the optimum (identifiability)."""
    fit = least_squares(DRIVE_UNKNOWNS, partial(drive_residuals, params), DRIVE_RESIDUALS, start)
    fit.extra["probes"] = probes = {}
    fitted = with_values(params, fit.values)
    bounds = {DRIVE_UNKNOWNS[1].key: DRIVE_UNKNOWNS[1].bounds} | {chosen[0]: chosen[3] for chosen in CHOSEN_DRIVE}
    for key in ("drive.gearbox_breakaway_ratio", *(chosen[0] for chosen in CHOSEN_DRIVE)):
        value = getattr(fitted.drive, key.split(".", 1)[1])
        low, high = bounds[key]
        step = PROBE_RELATIVE_STEP * value  # a probe stays inside the bounds: towards the wider side, at most to it
        if value + step > high:
            step = max(high - value, low - value, key=abs)
        probes[key] = (value, step, drive_residuals(with_values(fitted, {key: value + step}), {}) - fit.residuals)
    fit.evaluations += len(probes)
    return fit


def fit_drive_from_starts(params: RobotParams, starts=DRIVE_STARTS, engine=None) -> Fit:
    """:func:`fit_drive` from each of ``starts`` (the first guesses where a start leaves an
    unknown out): the fit with the lowest sum of squares, every start's outcome in its
    ``extra["starts"]`` as (start, values, sum of squares)."""
    fits = run_tasks({f"start{k}": partial(fit_drive, params, start or None) for k, start in enumerate(starts)}, engine)
    ordered = [fits[f"start{k}"] for k in range(len(starts))]
    best = min(ordered, key=lambda f: float(np.sum(f.residuals ** 2)))
    best.extra["starts"] = [({u.key: {**{v.key: v.first_guess for v in DRIVE_UNKNOWNS}, **start}[u.key]
                              for u in DRIVE_UNKNOWNS}, f.values, float(np.sum(f.residuals ** 2)))
                            for start, f in zip(starts, ordered)]
    best.evaluations = sum(f.evaluations for f in ordered)
    return best


def plant_residuals(params: RobotParams, values: dict[str, float]) -> np.ndarray:
    """The plant's two targets at ``values`` (K and R), in units of their tolerances."""
    speed, t_m = measure_plant(with_values(params, values))
    return np.array([(speed - TARGET_SPEED_M_S) / (SPEED_TOLERANCE * TARGET_SPEED_M_S),
                     (t_m - TARGET_T_M_S) / (T_M_TOLERANCE * TARGET_T_M_S)])


def fit_plant(params: RobotParams) -> tuple[RobotParams, tuple[float, float]]:
    """K and R alone (the friction held) fitted to the plant's speed and T_M: the parameters and
    the plant they give."""
    fit = least_squares(DRIVE_UNKNOWNS[2:], partial(plant_residuals, params), DRIVE_RESIDUALS[:2])
    fitted = with_values(params, fit.values)
    return fitted, measure_plant(fitted)


def measure_steering_torque(params: RobotParams, floor: FloorType) -> float:
    """The stepper's torque (N m) the steering needs: the mean of its magnitude through the steady
    middle half of a 90-degree turn and of the turn back, pooled. The mean, not the median: the
    stepper's torque steps between its drive's levels, and a median snaps to one of them, so it
    is not monotone in the floor's spin coefficient (RESULTS.md); both directions, because the
    frame's reaction makes one turn a few mN m harder than the other."""
    twin = _twin_on(floor, params)
    twin.run_for(0.2)
    middles = []
    for turn in (STEER_TURN_DEG, -STEER_TURN_DEG):
        twin.hardware.steering.move_to(twin.hardware.steer_chip.command + round(turn * params.steering.counts_per_wheel_degree))
        torques = np.abs(twin.experimenter.trace(0.8).steer_torque_nm)
        moving = np.nonzero(torques > 0.005)[0]
        if len(moving) < 20:
            return 0.0
        middles.append(torques[moving[len(moving) // 4]: moving[3 * len(moving) // 4]])
    return float(np.mean(np.concatenate(middles)))


def _twin_on(floor: FloorType, params: RobotParams) -> Twin:
    return Twin(TwinConfig(floor=floor.name), params, scene=load_scene("open", floor, params))


def tile_with_spin(spin: float) -> FloorType:
    return with_tile_spin(FLOOR_TYPES["tile"], spin)


def fit_tile_spin(params: RobotParams, start: float | None = None) -> Fit:
    """The tile's spin coefficient giving the 57 mNm steering torque (§6.3), one bounded unknown
    on the same least squares; the drive's unknowns do not enter the stepper's torque."""
    def residual(values: dict[str, float]) -> np.ndarray:
        torque = measure_steering_torque(params, tile_with_spin(values[SPIN_UNKNOWN.key]))
        return np.array([(torque - TARGET_STEERING_TORQUE_NM) / (TORQUE_TOLERANCE * TARGET_STEERING_TORQUE_NM)])

    return least_squares((SPIN_UNKNOWN,), residual, ("steering torque on tile",),
                         None if start is None else {SPIN_UNKNOWN.key: start})


def _magnetometer_figures():
    return calibrate_from_head_sweep(ExperimentContext(out_dir=Path("."), rerun=False, progress=False))


def check_all(params: RobotParams = DEFAULT_PARAMS, fit: bool = True, engine=None,
              progress: Callable[[str], None] | None = None) -> tuple[list[TargetResult], dict, dict]:
    """Run the fits (or only measure, ``fit=False``) and compare every target: (the targets,
    the fitted values, the fits by name: "drive", "spin"). The drive's starts (DRIVE_STARTS) and
    the final, independent measurements run on ``engine`` when one is given (the same figures
    either way; each least squares runs in turn, a step needing the last); ``progress(message)``
    follows the fits."""
    fitted_values: dict = {}
    fits: dict[str, Fit] = {}
    if fit:
        if progress is not None:
            progress(f"the drive from {len(DRIVE_STARTS)} starts (each a least squares of about a minute): "
                     "speed, T_M and the case-1 step")
        fits["drive"] = fit_drive_from_starts(params, engine=engine)
        params = with_values(params, fits["drive"].values)
        if progress is not None:
            progress(f"the drive: {fits['drive'].evaluations} twin runs; the tile's spin")
        fits["spin"] = fit_tile_spin(params)
        fitted_values.update(fits["drive"].values)
        fitted_values.update(fits["spin"].values)
        measured = run_tasks({"plant": partial(measure_plant, params),
                              "torque": partial(measure_steering_torque, params,
                                                tile_with_spin(fitted_values[SPIN_UNKNOWN.key])),
                              "step": partial(measure_case1_step, params),
                              "magnetometer": _magnetometer_figures}, engine)
        (speed, t_m), torque, step = measured["plant"], measured["torque"], measured["step"]
    else:
        measured = run_tasks({"plant": partial(measure_plant, params),
                              "torque": partial(measure_steering_torque, params, FLOOR_TYPES["tile"]),
                              "step": partial(measure_case1_step, params),
                              "magnetometer": _magnetometer_figures}, engine)
        (speed, t_m), torque, step = measured["plant"], measured["torque"], measured["step"]
    results = [
        TargetResult("drive speed at 12 V (§7.2)", TARGET_SPEED_M_S, speed, "m/s", SPEED_TOLERANCE, True),
        TargetResult("drive mechanical time constant T_M (§7.2)", TARGET_T_M_S, t_m, "s", T_M_TOLERANCE, True),
        TargetResult("steering torque on tile (§6.3)", TARGET_STEERING_TORQUE_NM, torque, "N m", TORQUE_TOLERANCE,
                     True),
    ]
    rise, case1 = step.rise_time_0_100_s, thesis.STEP_CASE_1
    command = case1["step_m"]
    results += [
        TargetResult("case-1 step: overshoot (§7.2a)", TARGET_CASE1_OVERSHOOT_PCT, step.overshoot_pct, "%",
                     OVERSHOOT_TOLERANCE, True),
        TargetResult("case-1 step: rise 0-100% (§7.2a)", TARGET_CASE1_RISE_S, rise, "s", STEP_TIME_TOLERANCE, True),
        TargetResult("case-1 step: first peak (§7.2a)", TARGET_CASE1_PEAK_S, step.peak_time_s, "s", STEP_TIME_TOLERANCE,
                     True),
        TargetResult("case-1 step: t_p - t_r (§7.2a)", case1["peak_minus_rise_s"], step.peak_time_s - rise, "s", 0.10,
                     False),
        TargetResult(f"case-1 step: final value short of the {command:g} m command (§7.2a)", command,
                     step.final_value_m, "m", 0.0, True, "the twin sticks past the command (RESULTS.md)"
                     if step.final_value_m > command else "", band=(0.0, command)),
    ]
    sonar = SonarArray(Twin(TwinConfig()).experimenter.truth.model)
    results += [
        TargetResult("sonar long-mode minimum range (§7.3)", thesis.SONAR_MIN_RANGE_LONG_M,
                     sonar.minimum_range_m("long"), "m", 0.10, False),
        TargetResult("sonar short-mode minimum range (§7.3: 10 cm, 7 at best)", thesis.SONAR_MIN_RANGE_SHORT_M,
                     sonar.minimum_range_m("short"), "m", 0.0, False,
                     band=(thesis.SONAR_MIN_RANGE_SHORT_BEST_M, thesis.SONAR_MIN_RANGE_SHORT_M)),
    ]
    sweep = measured["magnetometer"]
    for sensor in ("A", "B"):
        for key in ("T0", "Tmax", "Tmin"):
            results.append(TargetResult(f"magnetometer {sensor} {key} counts (§7.4)", thesis.MAGNETOMETER_COUNTS[sensor][key],
                                        getattr(sweep.counts[sensor], key), "counts", 0.01, False))
    bound = thesis.MAGNETOMETER_ANGLE_ERROR_DEG
    results.append(TargetResult(f"magnetometer angle error after calibration (§7.4: +/-{bound:g} degrees)", bound,
                                sweep.max_abs_angle_error_deg, "deg", 0.0, False, upper_bound=True))
    worst = thesis.SONAR_SHORT_ERROR_AT_10_CM_M
    short_error = mean_range_to_wall(thesis.SONAR_MIN_RANGE_SHORT_M, "short", 0)
    results.append(TargetResult(f"sonar short-mode error at 10 cm (Fig 7.6: at most {100 * worst:.2f} cm)", worst,
                                None if short_error is None else short_error - thesis.SONAR_MIN_RANGE_SHORT_M, "m",
                                0.0, False, band=(worst, 0.0)))
    return results, fitted_values, fits


def summary_entry(r: TargetResult) -> dict:
    """A target's entry in `twin reproduce`'s summary.json (what :func:`comparison_row` words)."""
    return {"target": r.target, "achieved": r.achieved, "unit": r.unit, "met": r.met, "fitted": r.fitted}


COMPARISON_HEADER = ("target", "thesis", "twin", "")


def comparison_row(name: str, entry: Mapping[str, Any]) -> tuple[str, str, str, str]:
    """A target beside the thesis, from its :func:`summary_entry`: the row of the report's
    calibration section and of the README's table. A checked (not fitted) row says "predicted"."""
    achieved = "-" if entry["achieved"] is None else f"{entry['achieved']:.4g}"
    return (name, f"{entry['target']:.4g} {entry['unit']}", f"{achieved} {entry['unit']}",
            ("met" if entry["met"] else "**not met**") + ("" if entry["fitted"] else " (predicted)"))


def format_results(results: list[TargetResult], fitted: dict, intervals: dict | None = None) -> str:
    """The targets' table; the fitted values below it, each with its 95% interval from
    ``intervals`` (key: [low, high], None where the targets do not determine it)."""
    lines = [f"{'target':<58}{'figure':>10}{'twin':>11}{'error':>9}  {'tolerance':>10}  status"]
    for r in results:
        err = r.relative_error
        status = "met" if r.met else "NOT MET"
        if not r.fitted:
            status += " (checked)"
        tolerance = (f"{r.band[0]:.3g}..{r.band[1]:.3g}" if r.band else "<= figure" if r.upper_bound
                     else f"{100 * r.tolerance:.0f}%")
        lines.append(f"{r.name:<58}{r.target:>10.4g}{(r.achieved if r.achieved is not None else float('nan')):>11.4g}"
                     f"{(100 * err if err is not None else float('nan')):>8.1f}%  {tolerance:>10}  {status}"
                     + (f"  [{r.note}]" if r.note else ""))
    if fitted:
        lines.append("")
        lines.append("fitted values (`twin calibrate --write` puts them into model/fitted.json), 95% intervals:")
        intervals = intervals or {}
        for key, value in fitted.items():
            band = intervals.get(key)
            lines.append(f"  {key} = {value:.6g}  " + (f"({band[0]:.4g} .. {band[1]:.4g})" if band else
                                                        "(not determined by the targets)"))
    return "\n".join(lines)
