"""Chapter 7 of the thesis on the twin: run every hardware test and write a report section per
test with the thesis's figures beside the twin's, the plots, and what matches and what does not.
"""

from __future__ import annotations


from calibration.targets import format_results
from experiments.runner import Results, report_sections

CHAPTER_7 = ("step-response", "turn-test", "trapezoidal", "curvature", "sonar-accuracy", "eeruf-crosstalk",
             "magnetometer")


def _fmt(value, unit: str = "", scale: float = 1.0, digits: int = 2) -> str:
    if value is None:
        return "-"
    return f"{value * scale:.{digits}f}{unit}"


def _step_response(m: dict) -> list[str]:
    c1 = m["cases"]["1"]
    t = m["thesis_case_1"]
    rows = ["| case | figure | thesis (measured) | twin | linear model |", "| --- | --- | --- | --- | --- |"]
    for case in ("1", "2", "3"):
        tw, lm = m["cases"][case], m["linear_model"][case]
        for key, label, unit in (("rise_time_0_100_s", "rise 0-100%", " s"), ("rise_time_s", "rise 10-90%", " s"),
                                 ("overshoot_pct", "overshoot", "%"),
                                 ("peak_time_s", "first peak", " s"), ("settling_time_s", "5% settling", " s")):
            thesis = _fmt(t.get(key), unit) if case == "1" and key in t else "-"
            rows.append(f"| {case} | {label} | {thesis} | {_fmt(tw[key], unit)} | {_fmt(lm.get(key), unit)} |")
        rows.append(f"| {case} | final value | {'short of 0.1 m' if case == '1' else '-'} | "
                    f"{_fmt(tw['final_value_m'], ' m', digits=4)} (dead band +/- "
                    f"{_fmt(tw.get('friction_dead_band_m'), ' mm', 1000, 1)}) | 0.1 m |")
    c2, c3 = m["cases"]["2"], m["cases"]["3"]
    side = "past" if c1["final_value_m"] > 0.1 else "short of"
    inside = abs(c1["final_value_m"] - 0.1) <= (c1.get("friction_dead_band_m") or 0) + 1e-4
    verdict = ("Case 1 is a calibration target: the gearbox's friction is fitted, with the motor's K and R, to its "
               "overshoot (%.1f%% against 24%%; calibration/RESULTS.md), the bridge coasting in the PWM's off-time as "
               "the robot's AND-gated bridge does. The rest follows: the thesis's rise is to the first crossing of "
               "the final value (its t_p - t_r = 0.16 s matches its model's 0.166 s only so): the twin's is %.2f s "
               "against 0.48 s, its first peak %.2f s against 0.64 s, both longer than the linear model's because "
               "the motor saturates for %.2f s, as the thesis explains. It comes to rest %.1f mm %s the command, "
               "%s the friction's dead band; the robot stopped short of it: that part of the target is %s (where "
               "a loop with static friction stops is sensitive to everything, and the fit is to the overshoot). "
               "Cases 2 and 3 are "
               "predictions: the coasting bridge damps the motor only while it is on, so case 3, critically damped "
               "in the linear model, overshoots by %.1f%% and stops %.1f mm from the command (its dead band "
               "%.1f mm), case 2 by %.1f%%."
               % (c1["overshoot_pct"], c1["rise_time_0_100_s"] or 0, c1["peak_time_s"] or 0, c1["saturated_s"],
                  abs(c1["final_value_m"] - 0.1) * 1000, side, "inside" if inside else "outside",
                  "not met" if side == "past" else "met", c3["overshoot_pct"], abs(c3["final_value_m"] - 0.1) * 1000,
                  (c3.get("friction_dead_band_m") or 0) * 1000, c2["overshoot_pct"]))
    return rows + ["", verdict, "", "![step response](step-response/step_response.png)"]


def _turn_test(m: dict) -> list[str]:
    rows = ["| case | max abs error (counts) | final abs error (counts) |", "| --- | --- | --- |"]
    for case, v in m["cases"].items():
        rows.append(f"| {case} | {v['max_abs_error_counts']} | {v['final_abs_error_counts']} |")
    return rows + ["", "On the smooth floor the planetary train lets the wheels roll round their contact circles, so the "
                   "drive chip sees only a few counts of error: a prediction (Fig 7.3 has no calibration role). The "
                   "high-friction behaviour the thesis describes (frame gyrating about pinned wheels) needs the tyres' "
                   "spin friction at the contact, which the model lumps into the steering shafts (model card).", "",
                   "![turn test](turn-test/turn_test.png)"]


def _trapezoidal(m: dict) -> list[str]:
    rows = ["| case | peak velocity | profile peak | accel ripple (RMS) | lag at 0.75 m | final error |",
            "| --- | --- | --- | --- | --- | --- |"]
    for case, v in m["cases"].items():
        rows.append(f"| {case} | {_fmt(v['peak_velocity_m_s'], ' m/s', digits=3)} | "
                    f"{_fmt(v['profile_peak_velocity_m_s'], ' m/s', digits=3)} | {_fmt(v['accel_ripple_m_s'], ' m/s', digits=3)} "
                    f"| {_fmt(v['lag_s'], ' s')} | {_fmt(v['final_position_error_m'], ' mm', 1000, 1)} |")
    return rows + ["", "Register velocity 7 is 0.323 m/s; the calibrated drive's top speed at 12 V is 0.30 m/s (§7.2), so "
                   "the twin saturates during the cruise and lags the profile, case 3 (lower gain) more than case 2. "
                   "The thesis calls 7 'the largest at which the drive can operate'.", "",
                   "![trapezoidal](trapezoidal/trapezoidal.png)"]


def _curvature(m: dict) -> list[str]:
    rows = ["| wheel direction | curvature (deg/m) |", "| --- | --- |"]
    for d, c in zip(m["wheel_direction_deg"], m["curvature_deg_per_m"]):
        rows.append(f"| {d:.1f} | {c:+.2f} |")
    return rows + ["", "A prediction: it arises from the misalignment (0.24, 0.48 degrees as fitted), the elastic steering "
                   "belt and the offset wheels' direction-dependent loads (with the wheels aligned it falls below 0.1 "
                   "degree per metre, tests/test_mechanism.py). The spec restates no numbers of Fig 7.5 to set beside "
                   "it; compare the plot with the figure.", "",
                   "![curvature](curvature/curvature.png)"]


def _sonar(m: dict) -> list[str]:
    rows = ["| mode | minimum range: thesis | twin | error at 1 m: twin |", "| --- | --- | --- | --- |"]
    for mode, thesis in (("short", "10 cm (7 cm at best)"), ("long", "about 40 cm")):
        at1 = [e for d, e in m[mode]["errors"] if abs(d - 1.0) < 1e-6]
        rows.append(f"| {mode} | {thesis} | {_fmt(m[mode]['min_range_m'], ' m')} | "
                    f"{_fmt(at1[0] if at1 else None, ' mm', 1000, 1)} |")
    return rows + ["", "The short mode reads short close in (down to about -1.2 cm at 10 cm; thesis at most -1.55 cm) and "
                   "both modes agree within a few millimetres from 45 cm to 2.5 m. The short mode's minimum range comes "
                   "from the transducer's ring-down after its own burst (after BINH at 0.4 ms), the long mode's from its "
                   "2.38 ms blanking.", "", "![sonar accuracy](sonar-accuracy/sonar_accuracy.png)"]


def _eeruf(m: dict) -> list[str]:
    rows = ["| test | sensor | readings | rejected | accepted mean |", "| --- | --- | --- | --- | --- |"]
    for test in ("a", "b", "c"):
        for sensor in ("1", "2"):
            v = m[test][sensor]
            rows.append(f"| {test} | {sensor} | {v['readings']} | {_fmt(v['rejected_fraction'], '%', 100, 0)} | "
                        f"{_fmt(v['accepted_mean_m'], ' m', digits=3)} |")
    mv = m["moving"]
    rows += ["", f"Moving at {mv['speed_m_s']:.3f} m/s with a {mv['period_s']:.2f} s period: "
             f"{_fmt(mv['rejection_uncompensated'], '%', 100, 0)} rejected without velocity compensation, "
             f"{_fmt(mv['rejection_compensated'], '%', 100, 0)} with it. By period (compensated): "
             + ", ".join(f"{p['period_s']:.2f} s: {_fmt(p['rejection_compensated'], '%', 100, 0)}" for p in m["moving_by_period"])
             + ". The thesis found shorter periods raise rejections (late echoes reverberating round the room); the "
             "twin follows one bounce only, so it shows no such rise: a known gap.", "",
             "![eeruf](eeruf-crosstalk/eeruf_crosstalk.png)"]
    return rows


def _magnetometer(m: dict) -> list[str]:
    rows = ["| sensor | figure | thesis | twin |", "| --- | --- | --- | --- |"]
    for sensor in ("A", "B"):
        for key in ("T0", "Tmax", "Tmin"):
            rows.append(f"| {sensor} | {key} | {m['thesis_counts'][sensor][key]} | {m['counts'][sensor][key]:.1f} |")
        c = m["coefficients"][sensor]
        rows.append(f"| {sensor} | c0, c1, c2 | {'0.05367, 4.6798, -3.8345' if sensor == 'A' else '0.05360, 4.6829, -3.9801'} "
                    f"| {c[0]:.5f}, {c[1]:.4f}, {c[2]:.4f} |")
    rows.append(f"| - | max angle error | +/-2 degrees | {m['max_abs_angle_error_deg']:.2f} degrees |")
    return rows + ["", "A calibration target: the counts are those of the thesis's sensors by construction (the count law "
                   "is the inverse of its fitted law); the robot's own calibration procedure on the twin's sweep then "
                   "recovers coefficients close to the thesis's, and the angle error shows the four-step undulation of "
                   "the head stepper's magnets.", "", "![magnetometer](magnetometer/magnetometer.png)"]


SECTIONS = {
    "step-response": ("§7.2a Step response of the drive (Fig 7.2)", _step_response),
    "turn-test": ("§7.2b Holding position during a turn on the spot (Fig 7.3)", _turn_test),
    "trapezoidal": ("§7.2c Trapezoidal profile (Fig 7.4)", _trapezoidal),
    "curvature": ("§7.2d Path curvature against wheel direction (Fig 7.5)", _curvature),
    "sonar-accuracy": ("§7.3a Range accuracy and minimum range (Fig 7.6)", _sonar),
    "eeruf-crosstalk": ("§7.3b EERUF crosstalk tests (Fig 7.8)", _eeruf),
    "magnetometer": ("§7.4 Magnetometer calibration (Fig 7.9-7.11)", _magnetometer),
}


def chapter_7(results: Results, calibration: tuple[list, dict]) -> list[str]:
    """The report's Chapter 7 lines: the calibration check (``check_all(fit=False)``'s result) and
    each experiment's section."""
    lines = ["## Chapter 7: the hardware tests on the twin", ""]
    lines += calibration_check_section(*calibration)
    lines += report_sections(results, CHAPTER_7, SECTIONS.__getitem__)
    return lines


def calibration_check_section(results: list, fitted: dict) -> list[str]:
    """The calibration targets measured with the committed parameter set (`twin calibrate
    --check-only`): every figure, the tolerance claimed, met or not."""
    missed = [r.name for r in results if not r.met]
    return ["### The calibration targets (`twin calibrate --check-only`)", "",
            "One parameter set for every experiment; the fitted rows were fitted once (calibration/RESULTS.md), the "
            "checked rows are its predictions. " + ("Not met: " + "; ".join(missed) + "." if missed else "All met."),
            "", "```", format_results(results, fitted), "```", ""]
