"""Impossible parameter sets are refused where they are made, naming the parameter."""

import pytest

from model.params import DEFAULT_PARAMS, ParameterError, RobotParams, WheelParams
from model.drive_motor import drive_motor_constants


def test_negative_mass_names_the_parameter():
    with pytest.raises(ParameterError, match=r"WheelParams\.mass_kg"):
        DEFAULT_PARAMS.with_changes(wheel={"mass_kg": -0.1})


def test_wheel_outside_the_chassis_is_refused():
    with pytest.raises(ParameterError, match=r"WheelParams\.triangle_radius_m.*outside the chassis"):
        DEFAULT_PARAMS.with_changes(wheel={"triangle_radius_m": 0.19})


def test_zero_gear_ratio_is_refused():
    with pytest.raises(ParameterError, match=r"SteeringParams\.gear_ratio"):
        DEFAULT_PARAMS.with_changes(steering={"gear_ratio": 0.0})
    with pytest.raises(ParameterError, match=r"DriveParams\.shaft_pulley_teeth"):
        DEFAULT_PARAMS.with_changes(drive={"shaft_pulley_teeth": 0})


def test_parts_heavier_than_the_total_are_refused():
    from model.robot import describe_robot

    heavy = DEFAULT_PARAMS.with_changes(battery={"mass_kg": 2.0})
    with pytest.raises(ParameterError, match=r"total_mass_kg"):
        describe_robot(heavy)


def test_unknown_group_or_field_is_refused():
    with pytest.raises(ParameterError, match="no parameter group"):
        DEFAULT_PARAMS.with_changes(wheels={"radius_m": 0.03})
    with pytest.raises(ParameterError, match="radius_mm"):
        DEFAULT_PARAMS.with_changes(wheel={"radius_mm": 30})


def test_direct_construction_validates_too():
    with pytest.raises(ParameterError, match=r"WheelParams\.radius_m"):
        RobotParams(wheel=WheelParams(radius_m=float("nan")))


def test_drive_motor_constants_reproduce_the_identified_plant():
    """K_MV = 0.025 m/(V s) and T_M = 0.15 s (§7.2) from the derived motor constants (no friction);
    the values fitted on the whole twin with the gearbox's friction give the same top speed."""
    derived = DEFAULT_PARAMS.with_changes(drive={"back_emf_v_s_per_rad": None, "armature_resistance_ohm": None})
    c = drive_motor_constants(derived)
    fitted = drive_motor_constants(DEFAULT_PARAMS)
    r, belt = DEFAULT_PARAMS.wheel.radius_m, DEFAULT_PARAMS.drive.belt_ratio
    k, resistance, friction = fitted.back_emf_v_s_per_rad, fitted.armature_resistance_ohm, \
        DEFAULT_PARAMS.drive.gearbox_friction_nm
    top_speed = (12.0 - friction * resistance / k) / k * r * belt  # K (12 - K w) / R = friction
    assert top_speed == pytest.approx(0.30, rel=0.01)
    assert fitted.back_emf_v_s_per_rad < c.back_emf_v_s_per_rad  # the friction made up by a smaller K
    assert (1 / c.back_emf_v_s_per_rad) * r * belt == pytest.approx(0.025)
    assert c.effective_inertia_kg_m2 * c.armature_resistance_ohm / c.back_emf_v_s_per_rad**2 == pytest.approx(0.15)
    assert c.no_load_robot_speed_m_s == pytest.approx(0.30)
    # A rated load of 300 mNm is well inside the stall torque (§6.3).
    assert c.stall_torque_nm > 2 * DEFAULT_PARAMS.drive.rated_output_torque_nm


def test_the_fitted_values_live_in_one_file_that_the_parameter_set_reads(tmp_path):
    """`twin calibrate --write` writes model/fitted.json; the drive's parameters and the tile's
    spin are read from it, not copied by hand."""
    from model.arenas import FLOOR_TYPES
    from model.fitted import FITTED, FITTED_FILE, load_fitted, write_fitted
    from model.params import DEFAULT_PARAMS

    assert load_fitted(FITTED_FILE) == FITTED
    assert DEFAULT_PARAMS.drive.gearbox_friction_nm == FITTED["drive.gearbox_friction_nm"]
    assert DEFAULT_PARAMS.drive.back_emf_v_s_per_rad == FITTED["drive.back_emf_v_s_per_rad"]
    assert DEFAULT_PARAMS.drive.armature_resistance_ohm == FITTED["drive.armature_resistance_ohm"]
    assert FLOOR_TYPES["tile"].friction[1] == FITTED["floor.tile.spin_m"]
    copy = tmp_path / "fitted.json"
    write_fitted({**FITTED, "drive.gearbox_friction_nm": 0.1234567}, copy)
    assert load_fitted(copy)["drive.gearbox_friction_nm"] == 0.123457
    with pytest.raises(ValueError, match="gave no value"):
        write_fitted({"drive.gearbox_friction_nm": 0.1}, copy)
    copy.write_text('{"drive.gearbox_friction_nm": 0.1}')
    with pytest.raises(ValueError, match="twin calibrate --write"):
        load_fitted(copy)


def test_calibrate_refuses_write_with_check_only(capsys):
    from cli.main import main

    assert main(["calibrate", "--write", "--check-only", "--quiet"]) == 2
    assert "--write" in capsys.readouterr().err
