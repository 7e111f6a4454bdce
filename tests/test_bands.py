"""Prediction bands (calibration/bands.py, `twin bands`): draws from the fit's confidence region,
a bands file written and read back, seed 0 inside its band, one-line errors on bad input."""

import json
from pathlib import Path

import numpy as np
import pytest

from calibration import bands
from calibration.bands import BandsError, band_figures, draw, load_region, overrides, read_bands
from cli.main import main
from experiments.spec import RunSpec
from experiments.sweep import run_spec
from model.fitted import FITTED

KEYS = ["drive.gearbox_friction_nm", "drive.back_emf_v_s_per_rad", "drive.armature_resistance_ohm"]


def fit_record(path: Path, correlation: float = -0.9) -> Path:
    """A fit's record in RESULTS.json's form: F_c, K, R with 4%, 2%, 3% standard deviations
    and F_c-K correlated by ``correlation``; the ratio and backlash with intervals alone."""
    sd = np.array([0.04 * FITTED[KEYS[0]], 0.02 * FITTED[KEYS[1]], 0.03 * FITTED[KEYS[2]]])
    corr = np.array([[1.0, correlation, 0.0], [correlation, 1.0, 0.0], [0.0, 0.0, 1.0]])
    unknown = {"bounds": [0.0, None], "half_width_95": 1.0, "interval_95": [0.0, 2.0]}
    record = {"provenance": {"git_commit": "0123456789"},
              "unknowns": {KEYS[0]: dict(unknown, bounds=[0.0, 0.3]), KEYS[1]: dict(unknown, bounds=[1.0, 4.0]),
                           KEYS[2]: dict(unknown, bounds=[5.0, 60.0]),
                           "drive.gearbox_breakaway_ratio": dict(unknown, bounds=[1.0, 4.0],
                                                                 interval_alone_95=[1.0, 2.5]),
                           "drive.backlash_deg": dict(unknown, interval_alone_95=[0.0, 2.4]),
                           "drive.gearbox_stribeck_speed_rad_s": dict(unknown, half_width_95=None),
                           "floor.tile.spin_m": dict(unknown, bounds=[0.001, 0.05],
                                                     half_width_95=0.1 * FITTED["floor.tile.spin_m"])},
              "covariance": {"keys": KEYS, "matrix": (corr * np.outer(sd, sd)).tolist()}}
    path.write_text(json.dumps(record))
    return path


def test_the_draws_follow_the_fit_s_covariance_stay_in_bounds_and_do_not_depend_on_n(tmp_path):
    region = load_region(fit_record(tmp_path / "RESULTS.json"))
    assert draw(region, 0) == {}  # sample 0: the committed set itself
    samples = [draw(region, k) for k in range(1, 1500)]
    assert draw(region, 7) == samples[6] and draw(region, 7, sample_seed=1) != samples[6]
    x = np.array([[s[k] for k in KEYS] for s in samples])
    assert np.corrcoef(x.T)[0, 1] == pytest.approx(-0.9, abs=0.03)
    assert np.std(x[:, 0]) / FITTED[KEYS[0]] == pytest.approx(0.04, rel=0.1)
    assert np.mean(x[:, 2]) == pytest.approx(FITTED[KEYS[2]], rel=0.005)
    ratios = np.array([s["drive.gearbox_breakaway_ratio"] for s in samples])
    assert ratios.min() >= 1.0 and ratios.max() <= 2.5 and ratios.max() - ratios.min() > 1.4  # uniform over it
    stribeck = [s["drive.gearbox_stribeck_speed_rad_s"] for s in samples]
    assert min(stribeck) >= bands.STRIBECK_RANGE_RAD_S[0] and max(stribeck) <= bands.STRIBECK_RANGE_RAD_S[1]
    spin = np.array([s["floor.tile.spin_m"] for s in samples])
    assert np.std(spin) / FITTED["floor.tile.spin_m"] == pytest.approx(0.1 / 1.96, rel=0.1)
    assert ("tile_spin_m", samples[0]["floor.tile.spin_m"]) in overrides(samples[0])  # a configuration override


def test_a_draw_outside_the_bounds_is_drawn_again(tmp_path):
    region = load_region(fit_record(tmp_path / "RESULTS.json"))
    tight = dict(region.bounds, **{KEYS[0]: (FITTED[KEYS[0]], 0.3)})  # only F_c above the fit allowed
    region = bands.Region(region.mean, region.covariance, region.spin, region.uniform, tight)
    assert all(draw(region, k)[KEYS[0]] >= FITTED[KEYS[0]] for k in range(1, 60))


def test_the_band_holds_seed_0_when_the_sample_includes_the_fit():
    """Sample 0 (the committed set) at an extreme of the sample: its value is the band's seed 0
    and lies within min..max; a failed sample (None) and non-numbers are left out."""
    figures = {0: {"x": 5.0, "name": "tile"}, 1: {"x": 1.0}, 2: {"x": 2.0}, 3: None, 4: {"x": 3.0}}
    b = band_figures(figures)
    assert set(b) == {"x"}
    assert b["x"]["seed_0"] == 5.0 and b["x"]["n"] == 4
    assert b["x"]["min"] == 1.0 and b["x"]["max"] == 5.0
    assert b["x"]["p5"] == pytest.approx(np.percentile([5.0, 1.0, 2.0, 3.0], 5))
    assert b["x"]["p95"] == pytest.approx(np.percentile([5.0, 1.0, 2.0, 3.0], 95))


def test_twin_bands_writes_a_file_that_reads_back_with_seed_0_the_committed_run(tmp_path, capsys):
    """Three sets of one cheap experiment (step-response, quick): the file has its provenance,
    the samples, each figure's band over the three runs, seed 0 the committed set's own run."""
    out = tmp_path / "bands.json"
    assert main(["bands", "--samples", "3", "--experiments", "step-response", "--quick", "--jobs", "1",
                 "--out", str(out), "--runs", str(tmp_path / "runs"), "--fit",
                 str(fit_record(tmp_path / "RESULTS.json")), "--quiet"]) == 0
    document = read_bands(out)
    assert document["provenance"]["git_commit"] and document["run"]["samples"] == 3
    assert document["samples"][0] == {} and len(document["samples"]) == 3
    committed = run_spec(RunSpec("step-response", 0, True, ()), tmp_path / "committed")
    overshoot = document["bands"]["step-response"]["cases.1.overshoot_pct"]
    assert overshoot["seed_0"] == committed["cases.1.overshoot_pct"] and overshoot["n"] == 3
    assert overshoot["min"] < overshoot["max"]  # the draws reached the runs
    for figure, b in document["bands"]["step-response"].items():
        assert b["min"] <= b["seed_0"] <= b["max"], figure
    assert document["case_1_target_met"]["of"] == 3
    assert main(["bands", "--samples", "3", "--experiments", "step-response", "--quick", "--jobs", "1",
                 "--out", str(out), "--runs", str(tmp_path / "runs"), "--fit", str(tmp_path / "RESULTS.json"),
                 "--quiet"]) == 0
    assert read_bands(out)["run"]["ran"] == 0  # a rerun reads the complete runs back


@pytest.mark.parametrize("argv, message", [
    (["--samples", "1"], "at least 2"),
    (["--experiments", "drive-square"], "not one of the experiments that depend on the fit"),
    (["--curvature-samples", "0"], "--curvature-samples is how many parameter sets"),
    (["--experiments", "nonsense"], "unknown experiment 'nonsense'"),
    (["--fit", "missing.json"], "cannot read the fit's record missing.json"),
    (["--jobs", "0"], "jobs must be a whole number of at least 1"),
])
def test_bad_input_is_a_one_line_error(tmp_path, capsys, argv, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fit = [] if "--fit" in argv else ["--fit", str(fit_record(tmp_path / "RESULTS.json"))]
    cheap = ["--samples", "2", "--experiments", "step-response", "--quick", "--jobs", "1"]  # were the mistake let by
    assert main(["bands", "--out", str(tmp_path / "b.json"), *cheap, *fit, *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and not (tmp_path / "b.json").exists()


def test_an_older_fit_record_is_named_with_what_to_run(tmp_path):
    path = tmp_path / "RESULTS.json"
    record = json.loads(fit_record(path).read_text())
    del record["unknowns"]["drive.backlash_deg"]["interval_alone_95"]
    path.write_text(json.dumps(record))
    with pytest.raises(BandsError, match="twin calibrate --results"):
        load_region(path)


def _bands_for(summary: dict, spread: float = 0.1) -> dict:
    """A bands document whose every figure's seed 0 is the summary's and whose 5th and 95th
    percentiles lie ``spread`` below and above it."""
    figures = {}
    for name in bands.ALLOWED_EXPERIMENTS:
        figures[name] = {path: {"seed_0": v, "p5": v * (1 - spread), "p95": v * (1 + spread), "min": v * 0.5,
                                "max": v * 1.5, "n": 8}
                         for path, v in summary["experiments"][name].items()
                         if isinstance(v, (int, float)) and not isinstance(v, bool)}
    return {"bands_version": bands.BANDS_VERSION, "written_utc": "2026-12-18T10:00:00+00:00",
            "provenance": {"git_commit": "0123456789abcdef", "git_dirty": False},
            "run": {"samples": 8, "runs": 48, "wall_s": 61.0, "jobs": 2}, "case_1_target_met": {"samples": 7, "of": 8},
            "bands": figures}


def test_the_readme_s_chapter_7_table_shows_each_dependent_prediction_s_band_beside_seed_0():
    """The band column: 5th to 95th percentile beside seed 0 for the rows the fit moves, "-" for
    the rest; one word, "missing", without bands.json; "stale" where its seed 0 is not the summary's."""
    from reports import readme

    summary = json.loads(readme.SUMMARY.read_text())
    e = summary["experiments"]
    lines = readme.chapter_7_table(readme.Figures(summary, bands=_bands_for(summary)))
    assert lines[0].startswith("The 5th to 95th percentile of each prediction over 8 parameter sets")
    assert "commit 0123456789, 2026-12-18" in lines[0] and "7 of the 8 sets meet the case-1 target" in lines[0]
    rows = {line.split(" | ")[0].lstrip("| "): line.split(" | ")[-1].rstrip(" |") for line in lines[4:]}
    r2, r3 = e["step-response"]["cases.2.rise_time_s"], e["step-response"]["cases.3.rise_time_s"]
    assert rows["7.2a cases 2, 3"].startswith(f"rise 10-90% {0.9 * r2:.2f} s to {1.1 * r2:.2f} s / "
                                              f"{0.9 * r3:.2f} s to {1.1 * r3:.2f} s; overshoot ")
    peak = e["trapezoidal"]["cases.2.peak_velocity_m_s"]
    assert rows["7.2c trapezoid, acceleration 1, velocity 7, 1.5 m"].startswith(
        f"peak {0.9 * peak:.3f} m/s to {1.1 * peak:.3f} m/s; ramp error ")
    assert rows["7.3a accuracy"] == "-" and rows["7.4 magnetometer (target)"] == "-"
    missing = readme.chapter_7_table(readme.Figures(summary))
    assert not missing[0].startswith("Bands")
    assert {line.split(" | ")[-1].rstrip(" |") for line in missing[2:]} == {"missing", "-"}
    stale = _bands_for(summary)
    stale["bands"]["trapezoidal"]["cases.2.peak_velocity_m_s"]["seed_0"] *= 1.01
    rows = {line.split(" | ")[0].lstrip("| "): line.split(" | ")[-1].rstrip(" |")
            for line in readme.chapter_7_table(readme.Figures(summary, bands=stale))[4:]}
    assert rows["7.2c trapezoid, acceleration 1, velocity 7, 1.5 m"] == "stale"
    assert rows["7.2a cases 2, 3"] != "stale"


def test_the_report_s_bands_section_lists_what_varies_beside_this_report_s_seed_0():
    from reports.chapters import bands_section

    class Run:  # a report's runs: the figures each experiment gave at seed 0
        def __init__(self, figures):
            self.figures = figures

        def metrics(self, name):
            return self.figures[name]

    document = _bands_for({"experiments": {name: {} for name in bands.ALLOWED_EXPERIMENTS}})
    document["bands"] = {"trapezoidal": {"lag": {"seed_0": 0.14, "p5": 0.12, "p95": 0.16, "min": 0.1, "max": 0.2, "n": 8},
                                         "distance_m": {"seed_0": 1.5, "p5": 1.5, "p95": 1.5, "min": 1.5, "max": 1.5,
                                                        "n": 8}}}
    lines = bands_section(document, Run({"trapezoidal": {"lag": 0.14, "distance_m": 1.5}}))
    assert "| trapezoidal | lag | 0.14 | 0.12 to 0.16 | 0.1 to 0.2 |" in lines
    assert not any("distance_m" in line for line in lines)  # the same in every set
    assert "| trapezoidal | lag | stale | 0.12 to 0.16 | 0.1 to 0.2 |" in bands_section(
        document, Run({"trapezoidal": {"lag": 0.15, "distance_m": 1.5}}))
    assert "No results/bands.json: `twin bands` writes it." in bands_section(None, Run({}))


def test_the_tile_spin_override_reaches_the_tile_and_leaves_the_other_floors():
    """A sample's tile spin is a configuration override: the twin's floor (its tyre patches' spin
    coefficient) takes it on tile; carpet and smooth keep their CHOSEN values (model/arenas.py)."""
    from model.arenas import FLOOR_TYPES
    from twin.runtime import Twin, TwinConfig, floor_of

    assert floor_of(TwinConfig(floor="tile", tile_spin_m=0.012)).friction[1] == 0.012
    assert floor_of(TwinConfig(floor="carpet", tile_spin_m=0.006)) == FLOOR_TYPES["carpet"]
    assert floor_of(TwinConfig(floor="smooth", tile_spin_m=0.012)) == FLOOR_TYPES["smooth"]
    assert Twin(TwinConfig(floor="tile", tile_spin_m=0.012)).experimenter.floor.friction[1] == pytest.approx(0.012)
    with pytest.raises(ValueError, match="tile_spin_m must be a positive number"):
        TwinConfig(tile_spin_m=-1.0)
