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
