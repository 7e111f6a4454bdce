"""The fit's machinery (calibration/identify.py, fit_report.py): intervals that say when the
targets do not determine an unknown, the missing extra named, the results' generated section."""

import numpy as np
import pytest

import calibration.identify as identify
from calibration.fit_report import BEGIN, END, update_results
from calibration.identify import SYSID_MISSING, SysidMissing, require_sysid, tolerance_intervals
from calibration.targets import DRIVE_UNKNOWNS, plant_residuals
from model.params import DEFAULT_PARAMS


def test_tolerance_intervals_are_the_linearised_95_percent_range_and_infinite_for_an_unseen_unknown():
    jac = np.array([[2.0, 0.0], [0.0, 0.5], [0.0, 0.0]])  # residuals in tolerances per unit of each unknown
    _, half = tolerance_intervals(jac)
    assert half == pytest.approx([0.5, 2.0])  # a tolerance (95%) of the target moves them by 1/slope
    _, half = tolerance_intervals(np.array([[1.0, 2.0], [2.0, 4.0]]))  # the two only seen together
    assert np.all(np.isinf(half))
    cov, half = tolerance_intervals(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))  # the third unseen
    assert np.isfinite(half[:2]).all() and np.isinf(half[2])
    assert cov[0, 0] == pytest.approx((1 / 1.96) ** 2)


def test_calibrate_without_the_sysid_extra_names_it(monkeypatch):
    monkeypatch.setattr(identify, "sysid", None)
    with pytest.raises(SysidMissing, match=r"\[sysid\]"):
        require_sysid()
    assert "\n" not in SYSID_MISSING


def test_the_generated_section_is_replaced_and_the_rest_kept(tmp_path):
    path = tmp_path / "RESULTS.md"
    path.write_text("# Results\n\nprose\n")
    update_results(path, f"{BEGIN}\nfirst\n{END}")
    update_results(path, f"{BEGIN}\nsecond\n{END}")
    text = path.read_text()
    assert text.startswith("# Results\n\nprose\n") and "second" in text and "first" not in text
    assert text.count(BEGIN) == 1


def test_the_plant_refit_from_two_starts_agrees_within_its_intervals():
    """K and R (the friction held) from the derived first guesses and from a far start: each
    lands inside the other's 95% interval, and the plant meets its targets."""
    a = identify.least_squares(DRIVE_UNKNOWNS[2:], lambda v: plant_residuals(DEFAULT_PARAMS, v), ("speed", "T_M"))
    b = identify.least_squares(DRIVE_UNKNOWNS[2:], lambda v: plant_residuals(DEFAULT_PARAMS, v), ("speed", "T_M"),
                               start={"drive.back_emf_v_s_per_rad": 2.9, "drive.armature_resistance_ohm": 40.0})
    for k, key in enumerate(a.values):
        assert np.isfinite(a.half_widths[k]) and a.half_widths[k] < 0.1 * a.values[key]
        assert abs(a.values[key] - b.values[key]) <= min(a.half_widths[k], b.half_widths[k]), key
    assert np.abs(a.residuals).max() < 1.0  # every plant target within its tolerance


def _synthetic_fits():
    """A drive fit whose F_c, K and R the targets hold (one residual each), its breakaway ratio
    and backlash seen only weakly (their intervals cross a bound), its Stribeck speed unseen."""
    from calibration.identify import Fit
    from calibration.targets import DRIVE_RESIDUALS, SPIN_UNKNOWN

    values = {"drive.gearbox_friction_nm": 0.25, "drive.gearbox_breakaway_ratio": 1.05,
              "drive.back_emf_v_s_per_rad": 1.9, "drive.armature_resistance_ohm": 18.0}
    jac = np.zeros((6, 4))
    jac[0, 0], jac[3, 1], jac[1, 2], jac[2, 3] = 100.0, 0.5, 50.0, 2.0
    cov, half = tolerance_intervals(jac)
    drive = Fit(tuple(DRIVE_UNKNOWNS), values, np.zeros(6), DRIVE_RESIDUALS, jac, cov, half, 10)

    def probe(value, step, row, slope):
        moved = np.zeros(6)
        moved[row] = slope * step
        return value, step, moved

    drive.extra["probes"] = {"drive.gearbox_breakaway_ratio": probe(1.05, 0.525, 3, 0.5),
                             "drive.gearbox_stribeck_speed_rad_s": probe(0.1, 0.05, 3, 0.0),
                             "drive.backlash_deg": probe(1.0, 0.5, 4, 0.8)}
    spin = Fit((SPIN_UNKNOWN,), {SPIN_UNKNOWN.key: 0.0102}, np.zeros(1), ("steering torque on tile",),
               np.array([[1000.0]]), np.array([[1e-6]]), np.array([0.001]), 3)
    return {"drive": drive, "spin": spin}


def test_an_interval_crossing_its_bounds_is_shown_cut_to_them_and_alike_in_both_tables():
    """The breakaway ratio (bounds 1 .. 2) at 1.05 +/- 2: not determined, 1 .. 2 in the
    fitted-values table and the identifiability table alike; the backlash cut at 0; the
    Stribeck speed unseen; F_c inside its bounds uncut; RESULTS.json's record the same."""
    from calibration.fit_report import fit_record, fit_section

    fits = _synthetic_fits()
    committed = {**fits["drive"].values, **fits["spin"].values}
    section = fit_section(fits, committed, 1.0, "twin calibrate --results")
    ratio = [line for line in section.splitlines() if line.startswith("| gearbox breakaway ratio")]
    assert len(ratio) == 2
    expected = "not determined: +/- 2 (1 .. 2, cut to its bounds 1 .. 2)"
    assert all(expected in line for line in ratio), ratio
    assert "-0.95" not in section
    backlash = next(line for line in section.splitlines() if line.startswith("| drive backlash"))
    assert "not determined: +/- 1.25 (0 .. 2.25, cut to its bounds 0 .. inf)" in backlash
    assert "not determined: anywhere in its bounds 0 .. inf" in section  # the Stribeck speed
    friction = [line for line in section.splitlines() if line.startswith("| gearbox sliding friction")]
    assert all("+/- 0.01 (0.24 .. 0.26) |" in line for line in friction), friction
    record = fit_record(fits)["unknowns"]
    assert record["drive.gearbox_breakaway_ratio"]["interval_95"] == pytest.approx([1.0, 2.0])
    assert record["drive.gearbox_breakaway_ratio"]["determined"] is False
    assert record["drive.backlash_deg"]["interval_alone_95"] == pytest.approx([0.0, 2.25])
    assert record["drive.gearbox_stribeck_speed_rad_s"]["interval_95"] is None


def test_a_step_without_a_peak_gives_finite_residuals_as_late_as_the_record(monkeypatch):
    """A far probe (a breakaway ratio of 3.5 in the low-friction basin) can give a step that
    never peaks: its time residuals are the record's end, not a crash of the whole fit."""
    import calibration.targets as targets
    from experiments.suite.step_response import StepFigures

    monkeypatch.setattr(targets, "measure_plant", lambda params: (0.3, 0.15))
    monkeypatch.setattr(targets, "measure_case1_step", lambda params: StepFigures(0.4, 0.0, None, None, 0.09, None))
    r = targets.drive_residuals(DEFAULT_PARAMS, {})
    record_s = targets.SUITE["step-response"].full["record_s"]
    assert np.all(np.isfinite(r))
    assert r[4] == pytest.approx((record_s - 0.64) / (0.1 * 0.64)) and r[3] == pytest.approx((record_s - 0.48) / 0.048)
