"""Calibration: the committed parameter set meets the fitted targets, and the fits find them."""

import pytest

import json
from pathlib import Path

from calibration.targets import (
    TARGET_CASE1_OVERSHOOT_PCT, TARGET_SPEED_M_S, TARGET_STEERING_TORQUE_NM, TARGET_T_M_S, fit_drive, fit_plant,
    measure_case1_step, measure_plant, measure_steering_torque, stops_short, with_values,
)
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
        fitted, _ = fit_plant(DEFAULT_PARAMS.with_changes(drive=drive))
        return measure_case1_step(fitted).overshoot_pct

    free, committed = overshoot(gearbox_friction_nm=0.0), overshoot(gearbox_friction_nm=0.1)
    assert free > committed + 10
    assert overshoot(gearbox_friction_nm=0.0, bridge_off_state="drive") < free - 20


def test_committed_parameters_stop_the_case_1_step_short_of_the_command():
    step = measure_case1_step(DEFAULT_PARAMS)
    assert stops_short(step) and step.final_value_m < 0.1  # §7.2a, fitted with the breakaway ratio


RECORDED_FIT = Path(__file__).resolve().parent.parent / "calibration" / "RESULTS.json"


@pytest.mark.slow
def test_a_refit_from_another_start_lands_inside_the_recorded_intervals_and_meets_the_targets():
    """`twin calibrate --results` recorded the fit (calibration/RESULTS.json); a least squares from
    another start, none of DRIVE_STARTS, every unknown moved by most of its interval or more,
    finds every determined unknown inside its interval again. (Starts farther out can end in the
    other basins RESULTS.md lists, F_c 0.14 or 0.08 N m: the fit runs from several.)"""
    recorded = json.loads(RECORDED_FIT.read_text())["unknowns"]
    start = {"drive.gearbox_friction_nm": 0.235, "drive.gearbox_breakaway_ratio": 2.0,
             "drive.back_emf_v_s_per_rad": 1.99, "drive.armature_resistance_ohm": 19.0}
    fit = fit_drive(DEFAULT_PARAMS, start)
    determined = {k: v for k, v in recorded.items() if v["determined"] and k in fit.values}
    assert set(determined) == {"drive.gearbox_friction_nm", "drive.back_emf_v_s_per_rad",
                               "drive.armature_resistance_ohm"}
    for key, r in determined.items():
        assert abs(fit.values[key] - r["value"]) <= r["half_width_95"], key
        assert abs(fit.values[key] - start[key]) > 0.6 * r["half_width_95"], key  # it moved: a real refit
    fitted = with_values(DEFAULT_PARAMS, fit.values)
    speed, t_m = measure_plant(fitted)
    step = measure_case1_step(fitted)
    assert speed == pytest.approx(TARGET_SPEED_M_S, rel=0.01)
    assert t_m == pytest.approx(TARGET_T_M_S, rel=0.02)
    assert step.overshoot_pct == pytest.approx(TARGET_CASE1_OVERSHOOT_PCT, rel=0.10)
    assert stops_short(step)
