"""The Chapter 7 experiments on the twin (quick variants, run once through the main job), and
the physics they must show. The assertions are about the mechanism, not the thesis's numbers."""

import contextlib
import io
import json

import pytest

from controllers.design import friction_dead_band_m
from experiments.context import ExperimentContext
from experiments.suite.curvature import drive_once
from model.params import DEFAULT_PARAMS
from model.scene import static_wheel_load_n
from experiments.runner import comparable_metrics
from cli.main import main


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("chapter7")
    progress = io.StringIO()
    with contextlib.redirect_stderr(progress):
        assert main(["reproduce", "--out", str(out), "--chapter", "7", "--quick", "--jobs", "2"]) == 0
    (out / "progress.txt").write_text(progress.getvalue())
    return out


def test_the_report_is_the_same_byte_for_byte_whatever_the_number_of_jobs(report, tmp_path):
    assert main(["reproduce", "--out", str(tmp_path), "--chapter", "7", "--quick", "--quiet", "--jobs", "1"]) == 0
    assert (tmp_path / "report.md").read_bytes() == (report / "report.md").read_bytes()
    for name in ("step-response", "trapezoidal", "magnetometer"):
        assert comparable_metrics(tmp_path / name) == comparable_metrics(report / name)  # the clocks aside


def test_parallel_runs_report_one_line_each_and_the_speed_apart(report):
    lines = (report / "progress.txt").read_text().splitlines()
    done = [line for line in lines if ": done in " in line]
    assert len(done) == 13  # eleven experiments, drive-square, the calibration check
    assert done[-1].startswith("[13/13] ") and any("calibration-check" in line for line in done)
    speed = json.loads((report / "speed.json").read_text())
    assert speed["overhead_ratio"] > 1.0 and speed["rounds"] == 3
    assert "speed.md" in (report / "report.md").read_text() and "overhead_ratio" not in (report / "report.md").read_text()


def metrics(report, name):
    return json.loads((report / name / "metrics.json").read_text())


def test_report_has_every_chapter_7_section_with_its_plot(report):
    text = (report / "report.md").read_text()
    for title in ("§7.2 ", "§7.2a", "§7.2b", "§7.2c", "§7.2d", "§7.3a", "§7.3b", "§7.4"):
        assert f"### {title}" in text
    for plot in ("step-response/step_response.png", "turn-test/turn_test.png", "trapezoidal/trapezoidal.png",
                 "curvature/curvature.png", "sonar-accuracy/sonar_accuracy.png", "eeruf-crosstalk/eeruf_crosstalk.png",
                 "magnetometer/magnetometer.png", "steering-gain/steering_gain.png",
                 "step-response-carpet/step_response.png", "curvature-carpet/curvature.png",
                 "steering-drift/steering_drift.png"):
        assert (report / plot).stat().st_size > 10_000, plot
        assert plot in text
    assert "that part of the target is " in text  # the report says plainly whether the twin departs
    for name in ("step-response", "turn-test", "trapezoidal", "curvature", "sonar-accuracy", "eeruf-crosstalk",
                 "magnetometer", "steering-gain", "step-response-carpet", "curvature-carpet", "steering-drift"):
        assert (report / name / "recording.rrd").stat().st_size > 1_000, name


def test_step_response_a_larger_gain_rises_faster_and_saturation_delays_the_peak(report):
    m = metrics(report, "step-response")
    cases, model = m["cases"], m["linear_model"]
    assert cases["2"]["rise_time_s"] < cases["3"]["rise_time_s"]
    # the lead's derivative action damps cases 2 and 3; case 1 is proportional only
    assert cases["1"]["overshoot_pct"] > max(cases["2"]["overshoot_pct"], cases["3"]["overshoot_pct"])
    # the motor saturates on a 0.1 m step: slower than the linear model
    assert cases["1"]["peak_time_s"] > model["1"]["peak_time_s"]
    assert cases["1"]["saturated_s"] > 0.1
    for case in ("1", "2", "3"):  # at rest inside the gearbox friction's dead band (case 3: about 1 cm)
        assert cases[case]["final_value_m"] == pytest.approx(0.1, abs=friction_dead_band_m(case) + 0.002)
        assert set(cases[case]) >= {"rise_time_s", "overshoot_pct", "peak_time_s", "settling_time_s", "final_value_m"}


def test_trapezoidal_profile_peaks_at_register_velocity_7_and_lower_gain_lags_more(report):
    m = metrics(report, "trapezoidal")
    v7 = 7 / DEFAULT_PARAMS.odometry.counts_per_m / 2.048e-3  # 7 counts per sample
    for case in ("2", "3"):
        assert m["cases"][case]["profile_peak_velocity_m_s"] == pytest.approx(v7, abs=0.5 / 10575 / 2.048e-3)
        assert m["cases"][case]["peak_velocity_m_s"] <= v7 + 0.01
    assert m["cases"]["3"]["lag_s"] > m["cases"]["2"]["lag_s"] > 0

def test_trapezoid_tells_the_two_compensators_apart(report):
    """A type-1 loop follows a ramp with an error of velocity over its velocity constant: case 3
    (K = 23) lags case 2 (K = 82) by about their gains' ratio, and starts later (its larger dead
    band); each velocity step of the profile gets its own acceleration figure."""
    c2, c3 = (metrics(report, "trapezoidal")["cases"][c] for c in ("2", "3"))
    assert 2.0 < c3["ramp_following_error_m"] / c2["ramp_following_error_m"] < 82 / 23 * 1.5
    assert c3["start_delay_s"] > c2["start_delay_s"] + 0.1
    profile = c2["profile_acceleration_m_s2"]
    assert profile == pytest.approx(1 / 256 / DEFAULT_PARAMS.odometry.counts_per_m / 2.048e-3 ** 2, rel=0.02)
    for case in (c2, c3):
        assert len(case["acceleration_by_step_m_s2"]) >= 5
    assert abs(c2["acceleration_by_step_m_s2"][0] - profile) < abs(c3["acceleration_by_step_m_s2"][0] - profile)


@pytest.fixture(scope="module")
def turn(report):
    """The turn test's figures (a fixture of its own, so that its tests can be run on another run)."""
    return metrics(report, "turn-test")


def turn_runs(m):
    """Every run of the turn test: (floor, "1" / "2" / "3" or "off", its figures)."""
    for floor, cases in m["cases"].items():
        for case, v in cases.items():
            yield floor, case, v
        yield floor, "off", m["loop_off"][floor]


def test_turn_test_turns_the_wheels_while_the_drive_holds(turn):
    """On every floor: the wheels turn (the whole 180 degrees on smooth and tile); the chip's error
    stays inside every case's dead band, so the motor never breaks the gearbox free."""
    m = turn
    assert set(m["cases"]) == set(m["loop_off"]) == {"smooth", "tile", "carpet"}
    for floor, case, v in turn_runs(m):
        if floor != "carpet":
            assert v["steering_turned_deg"] == pytest.approx(180.0, abs=0.5), (floor, case)
        assert v["steering_turned_deg"] > 10.0, (floor, case)  # carpet: the stepper slowed by the patches
        assert v["drive_motor_turned_deg"] < 0.1, (floor, case)  # the gearbox held
        if case != "off":
            assert v["max_abs_error_counts"] < v["dead_band_counts"], (floor, case)
    dead = {c: v["dead_band_counts"] for c, v in m["cases"]["smooth"].items()}
    assert dead["3"] > 2 * dead["2"]  # case 3's lower DC gain


def test_turn_test_the_tyres_grip_holds_the_frame_and_a_creeping_contact_would_not(turn):
    """With the loop off the patches' torque on the robot (the stepper's reaction on the frame) is
    several times below the moment the drive wheels' sliding grip holds about the centre, so the
    frame barely turns (tenths of a degree at most); at MuJoCo's default frictional impedance the
    contacts creep under that reaction and the frame turns ten times as far on tile and carpet."""
    off, creeping = turn["loop_off"], turn["creeping"]
    for floor, v in off.items():
        assert 0 < v["peak_patch_torque_nm"] < v["lateral_grip_nm"] / 3, floor
        assert v["frame_yaw_deg"] < 0.3, floor
        assert v["max_abs_motor_command"] == 0, floor  # unpowered
    for floor in ("tile", "carpet"):
        assert creeping[floor]["frame_yaw_deg"] > 5 * off[floor]["frame_yaw_deg"], floor
    assert off["smooth"]["peak_patch_torque_nm"] < off["tile"]["peak_patch_torque_nm"]  # the smooth floor's spin grip


def test_turn_test_the_loop_cannot_hold_a_frame_turning_about_its_centre(turn):
    """The frame barely turns, and about its centre, where the odometry wheel is: the wheel is
    dragged fewer counts than any dead band, so each case's frame yaws as the unpowered drive's
    does; the cases differ in what their gains make of the same error (case 2's K = 82 commands
    most, case 1's K = 1 least)."""
    for floor, cases in turn["cases"].items():
        off = turn["loop_off"][floor]
        for case, v in cases.items():
            assert v["odometry_counts"] < v["dead_band_counts"], (floor, case)
            assert v["frame_yaw_deg"] == pytest.approx(off["frame_yaw_deg"], rel=0.05, abs=0.01), (floor, case)
        command = {case: v["max_abs_motor_command"] for case, v in cases.items()}
        assert command["2"] > command["3"] > command["1"] > 0, floor


def test_turn_test_every_tyre_keeps_the_floor_through_every_turn(turn):
    for floor, case, v in turn_runs(turn):
        assert v["least_wheel_load_n"] > 0 and v["least_odometry_load_n"] > 0, (floor, case)


def test_steering_gain_oscillates_above_a_threshold_the_robots_gain_is_below(report):
    m = metrics(report, "steering-gain")
    for floor in ("smooth", "carpet"):
        trials = {t["gain"]: t for t in m["trials"][floor]}
        # held within a tenth of a degree (3 counts): on carpet the tyres' patches keep the twist
        # of the step, which the stepper holds against with a small error
        assert not trials[40]["oscillates"] and abs(trials[40]["final_error_counts"]) <= 3
        onset = m["onset_gain"][floor]
        if floor == "smooth":
            assert onset is not None
        if onset is not None:  # on carpet the patches damp the loop: it may not hunt at any gain tried
            assert onset > 40 and all(t["oscillates"] for g, t in trials.items() if g >= onset)


def test_carpet_runs_are_predictions_of_the_same_tests(report):
    tile, carpet = metrics(report, "step-response"), metrics(report, "step-response-carpet")
    assert tile["floor"] == "tile" and carpet["floor"] == "carpet"
    assert carpet["cases"]["1"]["overshoot_pct"] != tile["cases"]["1"]["overshoot_pct"]
    assert metrics(report, "curvature-carpet")["floor"] == "carpet"


def test_curvature_vanishes_for_aligned_wheels_and_misaligned_ones_slip_under_loads_that_move():
    """The wheels' loads and slips beside the curvature (§7.2d): the offset wheels' loads move
    with the direction (measured 14.0, 20.7, 10.1 N ahead; 14.0, 9.3, 21.5 N back); misaligned
    wheels fight each other, one of them slipping by about the misalignment (measured wheel 3
    -0.22 degrees ahead, wheel 2 +0.19 back), where aligned wheels barely slip (under 0.01);
    with the patches at the load at rest the curvature changes, a little (measured +1.802 against
    +1.808 deg/m back)."""
    context = ExperimentContext(out_dir=None, rerun=False, progress=False)
    aligned = DEFAULT_PARAMS.with_changes(steering={"misalignment_deg": (0.0, 0.0, 0.0)})
    straight = drive_once(context, 0.0, 0.3, aligned)
    bent = drive_once(context, 0.0, 0.3, DEFAULT_PARAMS)
    assert abs(straight.curvature_deg_per_m) < 0.2
    assert abs(bent.curvature_deg_per_m) > 2 * abs(straight.curvature_deg_per_m)
    back = drive_once(context, 180.0, 0.3, DEFAULT_PARAMS)
    at_rest = static_wheel_load_n(DEFAULT_PARAMS)
    for run in (bent, back):
        assert sum(run.wheel_load_n) == pytest.approx(3 * at_rest, rel=0.03)
        assert 0.1 < max(abs(v) for v in run.wheel_slip_deg) < 0.6
    assert bent.wheel_load_n[1] > 1.5 * bent.wheel_load_n[2] and back.wheel_load_n[2] > 1.5 * back.wheel_load_n[1]
    assert max(abs(v) for v in straight.wheel_slip_deg) < 0.05
    static = drive_once(context, 180.0, 0.3, DEFAULT_PARAMS.with_changes(simulation={"patch_load": "static"}))
    assert static.wheel_load_n == pytest.approx(back.wheel_load_n, abs=0.3)  # the floor's push is the same ...
    assert abs(static.curvature_deg_per_m - back.curvature_deg_per_m) > 0.001  # ... the spin torque's load is not


def test_on_the_carpet_the_wheels_settle_before_the_drive_so_the_curvature_is_the_drives():
    """The drive waits for the wheels to settle on the carpet before it starts (measured -0.15
    deg/m at 90 degrees; +68.5 when, at MuJoCo's default frictional impedance, the turn was slow
    and the drive began mid-turn)."""
    run = drive_once(ExperimentContext(out_dir=None, rerun=False, progress=False), 90.0, 0.3, floor="carpet")
    assert run.steering_settled
    assert abs(run.curvature_deg_per_m) < 2.0


def test_sonar_minimum_ranges_and_accuracy(report):
    m = metrics(report, "sonar-accuracy")
    assert 0.35 < m["long"]["min_range_m"] <= 0.5
    assert m["short"]["min_range_m"] <= 0.1
    for mode in ("short", "long"):
        for distance, error in m[mode]["errors"]:
            if 0.5 <= distance <= 2.0:
                assert error is not None and abs(error) < 0.01, (mode, distance, error)


def test_sonar_reaches_10_m_on_a_good_reflector_and_the_long_mode_reaches_further_on_a_poor_one(report):
    reach = metrics(report, "sonar-accuracy")["reach"]
    for mode in ("short", "long"):
        assert reach["painted"][mode]["farthest_m"] >= 10.0  # §7.3a: both reached the documented 10.5 m
    assert reach["cardboard"]["long"]["farthest_m"] > reach["cardboard"]["short"]["farthest_m"]


def test_eeruf_standing_baseline_and_speeds(report):
    m = metrics(report, "eeruf-crosstalk")
    speeds = m["by_speed"]
    assert speeds["0"]["speed_m_s"] == 0.0
    assert speeds["0"]["rejection_uncompensated"] == speeds["0"]["rejection_compensated"]  # nothing to compensate
    fastest = speeds[max(speeds, key=int)]
    assert fastest["speed_m_s"] > 0.05
    assert fastest["rejection_compensated"] <= fastest["rejection_uncompensated"]
    assert sum(b["readings"] for b in m["by_range"]) > 0


def test_a_reverberant_room_raises_the_rejections_at_a_shorter_period(report):
    standing = metrics(report, "eeruf-crosstalk")["standing_by_period"]
    painted = standing["painted"]
    assert painted["100"] > painted["250"] + 0.1  # the corners' second reflections, heard by the next sensors
    assert all(v == 0.0 for v in standing["cardboard"].values())  # diffuse walls: too weak


def test_eeruf_rejects_crosstalk_only_where_there_is_a_path_and_compensation_helps(report):
    m = metrics(report, "eeruf-crosstalk")
    assert m["b"]["2"]["rejected_fraction"] == 1.0
    for test in ("a", "c"):
        assert m[test]["1"]["rejected_fraction"] == 0.0 and m[test]["2"]["rejected_fraction"] == 0.0
    assert m["moving"]["rejection_compensated"] < m["moving"]["rejection_uncompensated"]


def test_magnetometer_calibration_recovers_the_field_direction(report):
    m = metrics(report, "magnetometer")
    assert m["readings"] == 420  # 315 degrees at 0.75 degrees a step
    for sensor in ("A", "B"):
        c = m["counts"][sensor]
        assert c["Tmin"] < c["T0"] < c["Tmax"]
        assert len(m["coefficients"][sensor]) == 3
    assert m["max_abs_angle_error_deg"] < 3.0


def test_unknown_chapter_is_a_clear_error(capsys):
    assert main(["reproduce", "--chapter", "9", "--out", "never"]) == 2
    assert "available: 4, 5, 7, 8" in capsys.readouterr().err


def test_the_three_calibration_conditions_give_the_thesis_coefficients():
    """Sensor A: the solved (c0, c1, c2) equal the printed ones (the thesis prints 4.7698 and
    3340 by mistake, sensors.md). Sensor B: c2 agrees, but the printed c0 = 0.05360 and
    c1 = 4.6829 do not satisfy the thesis's own conditions (H(T0) comes out -0.002 Oe); the
    conditions give c0 = 0.05564, c1 = 4.6996 (reported in the README)."""
    from navigation.onboard.magnetometer import solve_coefficients

    a = solve_coefficients(2654, 3073, 2340)
    for ours, printed in zip(a, (0.05367, 4.6798, -3.8345)):
        assert ours == pytest.approx(printed, rel=0.002)
    c0, c1, c2 = solve_coefficients(2715, 3150, 2394)
    assert c2 == pytest.approx(-3.9801, rel=0.002)
    assert c0 == pytest.approx(0.05564, rel=0.002) and c1 == pytest.approx(4.6996, rel=0.002)
    assert c0 != pytest.approx(0.05360, rel=0.02)  # the printed value is not the solution: reported, not hidden
