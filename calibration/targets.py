"""Calibration: the model's unknown physical parameters fitted, once, to the calibration targets
the spec names (experiments.md, sensors.md), and how far every target is from its figure.

Fitted here (the results are in the one parameter set, model/params.py, and in RESULTS.md):
* the drive motor's back-EMF constant and armature resistance, to the plant identified on the
  robot: 30 cm/s at 12 V (K_MV = 0.025 m/(V s)) and T_M = 0.15 s (§7.2), measured on the whole
  twin (every inertia, contact and belt of the model), open loop at full PWM;
* the drive gearbox's friction, its sliding level and its breakaway (static) ratio, to the case-1
  step's 24% overshoot and its final value short of the command (§7.2a: "static friction and
  backlash"), the plant's K and R refitted at every trial (the friction slows the plant), so
  that the step and the plant are met together;
* the office tile's spin (scrub) coefficient, to the 57 mNm the steering stepper needs on tile
  (§6.3), measured as the stepper's torque through the steady part of a turn.

Checked, not fitted (their figures are the model's predictions): the rest of the case-1 step
(rise, first peak), the sonar's accuracy and minimum ranges (sensors.md), the
magnetometer's counts and +/-2 degrees.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from functools import partial
from typing import Callable
from pathlib import Path

import numpy as np

from controllers.hctl1100 import Reg
from experiments.context import ExperimentContext
from experiments.suite.magnetometer import run as magnetometer_sweep
from experiments.suite.sonar_accuracy import read as sonar_reading
from experiments.suite.step_response import StepFigures, step_figures, step_on_twin
from experiments.registry import SUITE
from model import thesis
from model.arenas import FLOOR_TYPES, FloorType
from model.drive_motor import drive_motor_constants
from model.params import DEFAULT_PARAMS, RobotParams
from model.scene import load_scene
from twin.runtime import Twin, TwinConfig
from twin.sensors.sonar import SonarArray

TARGET_SPEED_M_S = thesis.DRIVE_SPEED_AT_12_V_M_S  # §7.2: about 30 cm/s at 12 V (K_MV = 0.025 m/(V s))
TARGET_T_M_S = thesis.DRIVE_TIME_CONSTANT_S  # §7.2
TARGET_STEERING_TORQUE_NM = thesis.STEERING_TORQUE_ON_TILE_NM  # §6.3: on office floor tile, at the motor
TARGET_CASE1_OVERSHOOT_PCT = thesis.STEP_CASE_1["overshoot_pct"]  # §7.2a, over the robot's final value
# The gearbox friction's fit (two unknowns, the case-1 step's overshoot and its final value short
# of the command): a grid of sliding levels F_c (N m) by breakaway ratios F_s / F_c. Where a loop
# with static friction comes to rest jumps about with every parameter (calibration/RESULTS.md), so
# the fit is a grid, not a descent: of the points whose step stops short of the command, the one
# whose overshoot is nearest the robot's 24% (a tie goes to the smaller ratio, then friction).
FRICTION_GRID_NM = tuple(round(0.0025 * i, 4) for i in range(8, 81))  # 0.02 to 0.2 N m
BREAKAWAY_RATIOS = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0)
PLANT_ITERATIONS = 3  # K and R from their first guesses to within 0.3% of the plant's targets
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
    twin.drive.idle()
    twin.drive_chip.write(Reg.MOTOR_COMMAND, 0x80 + 100)  # Init/Idle: the motor command port written directly
    x0 = twin.truth.xy[0]
    root = twin.truth.root_qpos_address
    times, _, qpos = twin.run_traced(1.2)
    xs = qpos[:, root] - x0
    t = np.asarray(times) - times[0]
    v = np.gradient(np.asarray(xs), t)
    v_ss = float(v[-150:].mean())
    return v_ss, float(t[np.argmax(v >= 0.632 * v_ss)])


def fit_plant(params: RobotParams, iterations: int = 3) -> tuple[RobotParams, tuple[float, float]]:
    """Back-EMF K and resistance R such that the twin's plant has the thesis's speed and T_M:
    speed goes as 1/K, T_M as R/K^2 (module drive_motor)."""
    c = drive_motor_constants(params)
    k, r = c.back_emf_v_s_per_rad, c.armature_resistance_ohm
    for _ in range(iterations):
        p = params.with_changes(drive={"back_emf_v_s_per_rad": k, "armature_resistance_ohm": r})
        speed, t_m = measure_plant(p)
        k_new = k * speed / TARGET_SPEED_M_S
        r = r * (TARGET_T_M_S / t_m) * (k_new / k) ** 2
        k = k_new
    fitted = params.with_changes(drive={"back_emf_v_s_per_rad": k, "armature_resistance_ohm": r})
    return fitted, measure_plant(fitted)


def measure_case1_step(params: RobotParams) -> StepFigures:
    """The case-1 0.1 m step (§7.2a) on the twin, as long as the experiment records it: its
    figures, the rise to the first crossing of the final value (the thesis's own, RESULTS.md)."""
    context = ExperimentContext(out_dir=Path("."), rerun=False, progress=False, params=params)
    t, y, _, _ = step_on_twin(context, "1", SUITE["step-response"].full["record_s"])
    return step_figures(t, y)


def friction_trial(params: RobotParams, friction: float, ratio: float = 1.0) -> tuple[RobotParams, StepFigures]:
    """One trial of the friction fit: K and R refitted to the plant at the sliding friction
    ``friction`` and breakaway ratio ``ratio``, from their first guesses (derived from T_M and
    K_MV, model/drive_motor.py), so that a trial depends on its friction alone and a refit of a
    fitted set finds it again; then the case-1 step."""
    trial = params.with_changes(drive={"gearbox_friction_nm": friction, "gearbox_breakaway_ratio": ratio,
                                       "back_emf_v_s_per_rad": None, "armature_resistance_ohm": None})
    fitted, _ = fit_plant(trial, iterations=PLANT_ITERATIONS)
    return fitted, measure_case1_step(fitted)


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


def choose_friction(trials: dict[tuple[float, float], StepFigures]) -> tuple[float, float]:
    """The (sliding friction, breakaway ratio) of the fit (FRICTION_GRID_NM's comment): the
    overshoot nearest the target among the trials that stop short, else among all of them (the
    report then shows the final value's miss)."""
    short = {key: step for key, step in trials.items() if stops_short(step)}
    pool = short or trials
    return min(pool, key=lambda key: (abs(pool[key].overshoot_pct - TARGET_CASE1_OVERSHOOT_PCT), key[1], key[0]))


def fit_gearbox_friction(params: RobotParams, engine=None, grid_nm=FRICTION_GRID_NM, ratios=BREAKAWAY_RATIOS,
                         progress: Callable[[int, int], None] | None = None) -> tuple[RobotParams, StepFigures]:
    """The gearbox's sliding friction and breakaway ratio (with K and R refitted to the plant at
    each) that give the case-1 step the robot's overshoot and a final value short of the command
    (choose_friction); every grid point is an independent trial, on ``engine`` when one is given.
    Returns the fitted parameters and their step's figures."""
    keys = [(f, r) for r in ratios for f in grid_nm]
    done = run_tasks({f"{f:g}/{r:g}": partial(friction_trial, params, f, r) for f, r in keys}, engine, progress)
    results = {(f, r): done[f"{f:g}/{r:g}"] for f, r in keys}
    return results[choose_friction({key: step for key, (_, step) in results.items()})]


def measure_steering_torque(params: RobotParams, floor: FloorType) -> float:
    """The stepper's torque (N m) through the steady middle half of a 90-degree turn."""
    twin = _twin_on(floor, params)
    twin.run_for(0.2)
    twin.steering.move_to(twin.steer_chip.command + round(STEER_TURN_DEG * params.steering.counts_per_wheel_degree))
    _, ctrl, _ = twin.run_traced(0.8)
    torques = np.abs(ctrl[:, twin._a_steer])
    moving = np.nonzero(torques > 0.005)[0]
    if len(moving) < 20:
        return 0.0
    middle = torques[moving[len(moving) // 4]: moving[3 * len(moving) // 4]]
    return float(np.median(middle))


def _twin_on(floor: FloorType, params: RobotParams) -> Twin:
    return Twin(TwinConfig(floor=floor.name), params, scene=load_scene("open", floor, params))


def fit_tile_spin(params: RobotParams, iterations: int = 3) -> tuple[float, float]:
    """The tile's spin coefficient giving the 57 mNm steering torque (torque ~ coefficient)."""
    tile = FLOOR_TYPES["tile"]
    spin = tile.friction[1]
    torque = measure_steering_torque(params, tile)
    for _ in range(iterations):
        floor = FloorType(tile.name, (tile.friction[0], spin, tile.friction[2]), tile.roughness_m, tile.rgba,
                          tile.description)
        torque = measure_steering_torque(params, floor)
        if torque <= 0:
            break
        spin *= TARGET_STEERING_TORQUE_NM / torque
    floor = FloorType(tile.name, (tile.friction[0], spin, tile.friction[2]), tile.roughness_m, tile.rgba,
                      tile.description)
    return spin, measure_steering_torque(params, floor)


def _magnetometer_figures():
    with tempfile.TemporaryDirectory() as tmp:
        return magnetometer_sweep(ExperimentContext(out_dir=Path(tmp), rerun=False, progress=False))


def check_all(params: RobotParams = DEFAULT_PARAMS, fit: bool = True, engine=None,
              progress: Callable[[int, int], None] | None = None) -> tuple[list[TargetResult], dict]:
    """Run the fits (or only measure, ``fit=False``) and compare every target; the independent
    trials and measurements run on ``engine`` when one is given (the same figures either way);
    ``progress(done, total)`` follows the friction grid."""
    fitted_values: dict = {}
    if fit:
        params, step = fit_gearbox_friction(params, engine, progress=progress)
        speed, t_m = measure_plant(params)
        c = drive_motor_constants(params)
        fitted_values["drive.gearbox_friction_nm"] = params.drive.gearbox_friction_nm
        fitted_values["drive.gearbox_breakaway_ratio"] = params.drive.gearbox_breakaway_ratio
        fitted_values["drive.back_emf_v_s_per_rad"] = c.back_emf_v_s_per_rad
        fitted_values["drive.armature_resistance_ohm"] = c.armature_resistance_ohm
        spin, torque = fit_tile_spin(params)
        fitted_values["floor.tile.spin_m"] = spin
    else:
        measured = run_tasks({"plant": partial(measure_plant, params),
                              "torque": partial(measure_steering_torque, params, FLOOR_TYPES["tile"]),
                              "step": partial(measure_case1_step, params),
                              "magnetometer": _magnetometer_figures}, engine)
        (speed, t_m), torque, step = measured["plant"], measured["torque"], measured["step"]
    results = [
        TargetResult("drive speed at 12 V (§7.2)", TARGET_SPEED_M_S, speed, "m/s", 0.01, True),
        TargetResult("drive mechanical time constant T_M (§7.2)", TARGET_T_M_S, t_m, "s", 0.02, True),
        TargetResult("steering torque on tile (§6.3)", TARGET_STEERING_TORQUE_NM, torque, "N m", 0.05, True),
    ]
    rise, case1 = step.rise_time_0_100_s, thesis.STEP_CASE_1
    command = case1["step_m"]
    results += [
        TargetResult("case-1 step: overshoot (§7.2a)", TARGET_CASE1_OVERSHOOT_PCT, step.overshoot_pct, "%", 0.10, True),
        TargetResult("case-1 step: rise 0-100% (§7.2a)", case1["rise_time_0_100_s"], rise, "s", 0.10, False),
        TargetResult("case-1 step: first peak (§7.2a)", case1["peak_time_s"], step.peak_time_s, "s", 0.10, False),
        TargetResult("case-1 step: t_p - t_r (§7.2a)", case1["peak_minus_rise_s"], step.peak_time_s - rise, "s", 0.10,
                     False),
        TargetResult(f"case-1 step: final value short of the {command:g} m command (§7.2a)", command,
                     step.final_value_m, "m", 0.0, True, "the twin sticks past the command (RESULTS.md)"
                     if step.final_value_m > command else "", band=(0.0, command)),
    ]
    sonar = SonarArray(Twin(TwinConfig()).model)
    results += [
        TargetResult("sonar long-mode minimum range (§7.3)", thesis.SONAR_MIN_RANGE_LONG_M,
                     sonar.minimum_range_m("long"), "m", 0.10, False),
        TargetResult("sonar short-mode minimum range (§7.3: 10 cm, 7 at best)", thesis.SONAR_MIN_RANGE_SHORT_M,
                     sonar.minimum_range_m("short"), "m", 0.0, False,
                     band=(thesis.SONAR_MIN_RANGE_SHORT_BEST_M, thesis.SONAR_MIN_RANGE_SHORT_M)),
    ]
    sweep = measured["magnetometer"] if not fit else _magnetometer_figures()
    for sensor in ("A", "B"):
        for key in ("T0", "Tmax", "Tmin"):
            results.append(TargetResult(f"magnetometer {sensor} {key} counts (§7.4)", thesis.MAGNETOMETER_COUNTS[sensor][key],
                                        getattr(sweep.counts[sensor], key), "counts", 0.01, False))
    bound = thesis.MAGNETOMETER_ANGLE_ERROR_DEG
    results.append(TargetResult(f"magnetometer angle error after calibration (§7.4: +/-{bound:g} degrees)", bound,
                                sweep.max_abs_angle_error_deg, "deg", 0.0, False, upper_bound=True))
    worst = thesis.SONAR_SHORT_ERROR_AT_10_CM_M
    short_error = sonar_reading(thesis.SONAR_MIN_RANGE_SHORT_M, "short", 0)
    results.append(TargetResult(f"sonar short-mode error at 10 cm (Fig 7.6: at most {100 * worst:.2f} cm)", worst,
                                None if short_error is None else short_error - thesis.SONAR_MIN_RANGE_SHORT_M, "m",
                                0.0, False, band=(worst, 0.0)))
    return results, fitted_values


def format_results(results: list[TargetResult], fitted: dict) -> str:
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
        lines.append("fitted values (`twin calibrate --write` puts them into model/fitted.json):")
        for key, value in fitted.items():
            lines.append(f"  {key} = {value:.6g}")
    return "\n".join(lines)
