"""Calibration: the committed parameter set meets the fitted targets, and the fits find them."""

import pytest

from calibration.targets import (
    TARGET_CASE1_OVERSHOOT_PCT, TARGET_SPEED_M_S, TARGET_STEERING_TORQUE_NM, TARGET_T_M_S, choose_friction,
    fit_gearbox_friction, fit_plant, measure_case1_step, measure_plant, measure_steering_torque, stops_short,
)
from experiments.suite.step_response import StepFigures
from model.arenas import FLOOR_TYPES
from model.drive_motor import drive_motor_constants
from model.params import DEFAULT_PARAMS


def test_committed_parameters_meet_the_plant_targets():
    speed, t_m = measure_plant(DEFAULT_PARAMS)
    assert speed == pytest.approx(TARGET_SPEED_M_S, rel=0.01)
    assert t_m == pytest.approx(TARGET_T_M_S, rel=0.02)


def test_committed_tile_meets_the_steering_torque_target_and_smooth_floors_need_less():
    tile = measure_steering_torque(DEFAULT_PARAMS, FLOOR_TYPES["tile"])
    smooth = measure_steering_torque(DEFAULT_PARAMS, FLOOR_TYPES["smooth"])
    assert tile == pytest.approx(TARGET_STEERING_TORQUE_NM, rel=0.05)
    assert smooth < 0.7 * tile  # §6.3: "much less on smooth floors"


def test_plant_fit_recovers_the_targets_from_a_wrong_start():
    wrong = DEFAULT_PARAMS.with_changes(drive={"back_emf_v_s_per_rad": 2.9, "armature_resistance_ohm": 20.0})
    speed, _ = measure_plant(wrong)
    assert abs(speed - TARGET_SPEED_M_S) > 0.03  # really wrong
    fitted, (speed, t_m) = fit_plant(wrong)
    assert speed == pytest.approx(TARGET_SPEED_M_S, rel=0.01)
    assert t_m == pytest.approx(TARGET_T_M_S, rel=0.02)
    c = drive_motor_constants(fitted)
    assert c.back_emf_v_s_per_rad == pytest.approx(DEFAULT_PARAMS.drive.back_emf_v_s_per_rad, rel=0.02)


def test_committed_parameters_meet_the_case_1_overshoot_and_predict_its_rise_and_peak():
    step = measure_case1_step(DEFAULT_PARAMS)
    assert step.overshoot_pct == pytest.approx(TARGET_CASE1_OVERSHOOT_PCT, rel=0.10)
    assert step.rise_time_0_100_s == pytest.approx(0.48, rel=0.10)  # §7.2a, not fitted
    assert step.peak_time_s == pytest.approx(0.64, rel=0.10)


def test_gearbox_friction_damps_the_coasting_bridge_and_the_averaging_bridge_damps_more():
    """Without friction the coasting bridge's loop is lightly damped (its back-EMF brakes only
    while the bridge is on); friction damps it; the averaging bridge damps it more at any friction."""
    def overshoot(**drive):
        fitted, _ = fit_plant(DEFAULT_PARAMS.with_changes(drive=drive), iterations=2)
        return measure_case1_step(fitted).overshoot_pct

    free, committed = overshoot(gearbox_friction_nm=0.0), overshoot(gearbox_friction_nm=0.1)
    assert free > committed + 10
    assert overshoot(gearbox_friction_nm=0.0, bridge_off_state="drive") < free - 20


def test_committed_parameters_stop_the_case_1_step_short_of_the_command():
    step = measure_case1_step(DEFAULT_PARAMS)
    assert stops_short(step) and step.final_value_m < 0.1  # §7.2a, fitted with the breakaway ratio


def _step(overshoot_pct: float, final_m: float) -> StepFigures:
    return StepFigures(0.3, overshoot_pct, 0.64, 1.0, final_m, 0.48)


def test_the_friction_fit_takes_the_overshoot_nearest_the_target_among_steps_that_stop_short():
    trials = {(0.10, 1.0): _step(24.0, 0.1024),  # the best overshoot, but past the command
              (0.14, 1.0): _step(25.4, 0.09995),
              (0.14, 2.0): _step(24.9, 0.0999),
              (0.16, 1.0): _step(27.0, 0.0978)}
    assert choose_friction(trials) == (0.14, 2.0)
    assert choose_friction({k: v for k, v in trials.items() if k != (0.14, 2.0)}) == (0.14, 1.0)
    ties = {(0.14, 2.0): _step(25.0, 0.0999), (0.14, 1.0): _step(25.0, 0.0999)}
    assert choose_friction(ties) == (0.14, 1.0)  # a tie goes to the plainer friction
    past = {(0.10, 1.0): _step(24.0, 0.1024), (0.12, 1.0): _step(30.0, 0.1010)}
    assert choose_friction(past) == (0.10, 1.0)  # none stops short: the overshoot decides, the report shows it


def test_friction_fit_recovers_the_committed_friction_from_a_frictionless_start():
    start = DEFAULT_PARAMS.with_changes(drive={"gearbox_friction_nm": 0.0, "gearbox_breakaway_ratio": 1.0})
    committed = DEFAULT_PARAMS.drive
    grid = (0.10, committed.gearbox_friction_nm, 0.18)  # a small grid round it: the full one is `twin calibrate`
    fitted, step = fit_gearbox_friction(start, grid_nm=grid, ratios=(1.0, committed.gearbox_breakaway_ratio))
    assert fitted.drive.gearbox_friction_nm == pytest.approx(committed.gearbox_friction_nm)
    assert fitted.drive.gearbox_breakaway_ratio == pytest.approx(committed.gearbox_breakaway_ratio)
    assert stops_short(step)
    assert step.overshoot_pct == pytest.approx(TARGET_CASE1_OVERSHOOT_PCT, rel=0.10)
    speed, t_m = measure_plant(fitted)  # K and R refitted with it
    assert speed == pytest.approx(TARGET_SPEED_M_S, rel=0.01)
    assert t_m == pytest.approx(TARGET_T_M_S, rel=0.02)
