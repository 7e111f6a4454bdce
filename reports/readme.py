"""The README's result tables, rendered from a `twin reproduce` run's ``summary.json``.

Every number in these tables comes from the summary (the committed copy is
``results/summary.json``), the Chapter 8 distributions from `twin reproduce --full`'s
``results/distributions.json``, the Chapter 7 bands from `twin bands`'s ``results/bands.json``; the
thesis's column comes from model/thesis.py; the words are here.
In the README each table stands between ``<!-- table: NAME -->`` and ``<!-- end table -->``.

    python -m reports.readme            # rewrite the README's tables from results/*.json
    python -m reports.readme --check    # exit 1 (and say which) if a table differs

Both read and write the checkout in the current folder (``README.md``, ``results/``), not the
folder the package was installed into; run them from the project's checkout, or name the files.

tests/test_readme.py runs the check, so a README edited by hand, or a summary changed without
its tables, fails the test suite. Every figure read by path is first checked against its
experiment's result type (experiments.registry.check_figure_path), so a field renamed in the code
fails the render at once, though the committed summary still holds the old name.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from typing import Callable

from calibration.bands import read_bands
from experiments.registry import SUITE, check_figure_path
from experiments.visits import STALL_S
from model import thesis
from model.params import DEFAULT_PARAMS
from reports.distributions import collision_text, moved_most_text, seed_0_visit_text
from reports.markdown import table as _table
from reports.model_table import model_table as _model_table

README = Path("README.md")  # relative to the checkout it is run in
SUMMARY = Path("results") / "summary.json"
DISTRIBUTIONS = Path("results") / "distributions.json"  # `twin reproduce --full`'s, where it has run
BANDS = Path("results") / "bands.json"  # `twin bands`'s, where it has run
BLOCK = re.compile(r"(<!-- table: (?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(<!-- end table -->)", re.S)


class Figures:
    """Reads a summary: ``e(name, path)`` an experiment's figure, ``target(name)`` a calibration row;
    ``full``: `twin reproduce --full`'s distributions.json, or None; ``bands``: `twin bands`'s
    bands.json, or None (``band(name, path)`` one figure's)."""

    def __init__(self, summary: dict, full: dict | None = None, bands: dict | None = None):
        self.summary = summary
        self.full = full
        self.bands = bands

    def band(self, experiment: str, path: str) -> dict | None:
        """One figure's band from bands.json, or None where the file has no such figure."""
        check_figure_path(SUITE[experiment].result_type, path)
        return ((self.bands or {}).get("bands", {}).get(experiment) or {}).get(path)

    def e(self, experiment: str, path: str):
        check_figure_path(SUITE[experiment].result_type, path)  # a renamed field fails here, not at the next run
        try:
            return self.summary["experiments"][experiment][path]
        except KeyError:
            raise KeyError(f"summary.json has no figure {path!r} of {experiment!r}: run `twin reproduce` "
                           "(every chapter) and copy its summary.json to results/") from None

    def has(self, experiment: str, path: str) -> bool:
        """Whether the summary holds that figure of that experiment."""
        return path in self.summary.get("experiments", {}).get(experiment, {})

    def target(self, name: str) -> dict:
        rows = self.summary.get("calibration") or {}
        found = [row for key, row in rows.items() if key.startswith(name)]
        if not found:
            raise KeyError(f"summary.json has no calibration target starting {name!r}")
        return found[0]


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _cm(x: float | None, digits: int = 1) -> str:
    return "-" if x is None else f"{100 * x:.{digits}f} cm"


def provenance_line(summary: dict) -> list[str]:
    p = summary["provenance"]
    commit = (p.get("git_commit") or "no git")[:10] + (" (with local changes)" if p.get("git_dirty") else "")
    machine = p["machine"]
    return [f"From `twin reproduce` at commit {commit}, {summary['written_utc'][:10]}, on {machine['system']} "
            f"{machine['machine']}, Python {p['python']}, MuJoCo {p['versions'].get('mujoco')}; seed "
            f"{summary['run']['seed']}{', quick' if summary['run']['quick'] else ''}; the experiments and the report "
            f"took {summary['run']['wall_s']:.0f} s with {summary['run']['jobs']} at a time (`results/summary.json`)."]


def model_table(f: Figures) -> list[str]:
    return _model_table(f.summary["model"], DEFAULT_PARAMS)


def design_table(f: Figures) -> list[str]:
    rows = []
    for case, c in f.summary["design"]["cases"].items():
        t = thesis.DESIGN_PREDICTIONS[case]
        poles = ", ".join(f"{re:.3f}{im:+.3f}j" if im else f"{re:.3f}" for re, im in c["poles"]
                          if abs(re) < 1000 and im >= 0)
        printed = ", ".join(f"{re:g}{im:+g}j" if im else f"{re:g}" for re, im in t["poles"] if im >= 0)
        figures = [f"{k} {t[k]:g}" for k in ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_time_s")
                   if k in t]
        twin = [f"overshoot_pct {c['overshoot_pct']:.2f}"] + [f"{k} {c[k]:.3g}" for k in
                                                              ("settling_time_s", "rise_time_s", "peak_time_s")
                                                              if k in t and c.get(k) is not None]
        rows.append((f"{case} ({c['K']}, {c['A']}, {c['B']})",
                     f"K_c {t['K_c']:g}; poles {printed}; " + "; ".join(figures),
                     f"K_c {c['K_c']:.4f}; poles {poles}; " + "; ".join(twin)))
    return _table(("case (K, A, B)", "thesis (printed)", "twin (exact step of the same loop)"), rows)


def calibration_table(f: Figures) -> list[str]:
    rows = []
    for name, r in (f.summary.get("calibration") or {}).items():
        achieved = "-" if r["achieved"] is None else f"{r['achieved']:.4g}"
        rows.append((name, f"{r['target']:.4g} {r['unit']}", f"{achieved} {r['unit']}",
                     ("met" if r["met"] else "**not met**") + ("" if r["fitted"] else " (predicted)")))
    return _table(("target", "thesis", "twin", ""), rows)


TURN_FLOORS = ("smooth", "tile", "carpet")  # experiments/suite/turn_test.py's


def turn_test_rows(f: Figures) -> list[tuple[str, str, str]]:
    """§7.2b's rows: the drive loop off (what the floor does to the frame) and cases 1, 2, 3, each
    verdict chosen by the figures."""
    e = f.e
    off = lambda floor, name: e("turn-test", f"loop_off.{floor}.{name}")  # noqa: E731
    case = lambda floor, c, name: e("turn-test", f"cases.{floor}.{c}.{name}")  # noqa: E731
    floors = " / ".join(TURN_FLOORS)
    turn = e("turn-test", "turn_deg")
    short = [(floor, min(off(floor, "steering_turned_deg"), *(case(floor, c, "steering_turned_deg") for c in "123")))
             for floor in TURN_FLOORS]
    short = [(floor, turned) for floor, turned in short if turned < turn - 1.0]
    yaws = " / ".join(f"{off(floor, 'frame_yaw_deg'):.2f}" for floor in TURN_FLOORS)
    dragged = " / ".join(str(off(floor, "odometry_counts")) for floor in TURN_FLOORS)
    loop_off = (f"frame yaw {yaws} degrees ({floors}); the odometry wheel dragged {dragged} counts"
                + "".join(f"; on {floor} the wheels turn only {turned:.0f} of {turn:.0f} degrees in the record"
                          for floor, turned in short))
    torque = " / ".join(f"{off(floor, 'peak_patch_torque_nm'):.2f}" for floor in TURN_FLOORS)
    grip = " / ".join(f"{off(floor, 'lateral_grip_nm'):.1f}" for floor in TURN_FLOORS)
    creep = " / ".join(f"{e('turn-test', f'creeping.{floor}.frame_yaw_deg'):.2f}" for floor in TURN_FLOORS)
    pinned = max(off(floor, "frame_yaw_deg") for floor in TURN_FLOORS) >= 0.5
    loop_off += (f"; the patches put at most {torque} N m on the frame against the tyres' grip of {grip} N m; "
                 f"a creeping contact (MuJoCo's default impedance) would turn it {creep} degrees"
                 + ("" if pinned else " (**differs**: the grip holds the frame)"))
    errors = " and ".join(" / ".join(str(case(floor, c, "max_abs_error_counts")) for c in "123") for floor in TURN_FLOORS)
    inside = all(case(floor, c, "max_abs_error_counts") < case(floor, c, "dead_band_counts")
                 for floor in TURN_FLOORS for c in "123")
    motor = max(case(floor, c, "drive_motor_turned_deg") for floor in TURN_FLOORS for c in "123")
    moves = motor > e("turn-test", "backlash_deg")
    alike = all(abs(case(floor, c, "frame_yaw_deg") - off(floor, "frame_yaw_deg"))
                <= max(0.05 * off(floor, "frame_yaw_deg"), 0.01) for floor in TURN_FLOORS for c in "123")
    loop_on = (f"error at most {errors} counts (cases 1 / 2 / 3; {floors}), "
               + ("inside" if inside else "beyond") + " the dead bands; the drive motor turns at most "
               f"{motor:.2f} degrees: " + ("a case moves the motor" if moves else "no case moves the motor")
               + ("; the frame yaws as with the loop off (**alike**)" if alike
                  else "; the cases' frame yaws differ from the loop off's"))
    return [("7.2b turn test, drive loop off", "on a high-friction floor the wheels pin and the frame gyrates", loop_off),
            ("7.2b turn test, cases 1 / 2 / 3", "the loop holds the frame if fast enough", loop_on)]


BAND_MISSING, BAND_STALE = "missing", "stale"


def _band_cell(f: Figures, parts: list[tuple[str, str, tuple[str, ...], Callable[[float], str]]]) -> str:
    """A band cell: each (label, experiment, figures, format) as 'label LOW to HIGH / ...' over the
    fit's confidence region (5th to 95th percentile); "missing" without bands.json or a figure,
    "stale" where the bands' seed 0 is not the summary's (they were made at other code)."""
    if f.bands is None:
        return BAND_MISSING
    cells = []
    for label, experiment, paths, show in parts:
        ranges = []
        for path in paths:
            b = f.band(experiment, path)
            if b is None:
                return BAND_MISSING
            seed_0 = f.e(experiment, path)
            if b["seed_0"] is None or seed_0 is None or not math.isclose(b["seed_0"], seed_0, rel_tol=1e-9,
                                                                         abs_tol=1e-12):
                return BAND_STALE
            low, high = show(b["p5"]), show(b["p95"])
            ranges.append(low if low == high else f"{low} to {high}")
        cells.append(f"{label} " + " / ".join(ranges))
    return "; ".join(cells)


def bands_line(f: Figures) -> list[str]:
    """Where the Chapter 7 table's bands come from (nothing without bands.json: its cells say so)."""
    if f.bands is None:
        return []
    p, run = f.bands["provenance"], f.bands["run"]
    commit = (p.get("git_commit") or "no git")[:10] + (" (with local changes)" if p.get("git_dirty") else "")
    met = f.bands.get("case_1_target_met")
    return [f"Bands: the 5th to 95th percentile of each prediction over {run['samples']} parameter sets drawn from the "
            f"fit's confidence region (calibration/RESULTS.json; the committed set among them), from `twin bands` at "
            f"commit {commit}, {f.bands['written_utc'][:10]}, {run['runs']} runs in {run['wall_s']:.0f} s with "
            f"{run['jobs']} at a time (`results/bands.json`)"
            + (f"; {met['samples']} of the {met['of']} sets meet the case-1 target." if met else "."), ""]


def chapter_7_table(f: Figures) -> list[str]:
    e = f.e
    c1 = "step-response"
    dead = e(c1, "cases.1.friction_dead_band_m")
    final1 = e(c1, "cases.1.final_value_m") - thesis.STEP_CASE_1["step_m"]
    t = thesis.STEP_CASE_1
    curvature = e("curvature", "curvature_deg_per_m")
    errors = [(d, x) for d, x in e("sonar-accuracy", "long.errors") + e("sonar-accuracy", "short.errors")
              if x is not None and 0.45 <= d <= 2.5]
    counts = [abs(e("magnetometer", f"counts.{s}.{k}") / thesis.MAGNETOMETER_COUNTS[s][k] - 1)
              for s in ("A", "B") for k in ("T0", "Tmax", "Tmin")]
    rows = [
        ("7.2a case-1 step (target)",
         f"overshoot {t['overshoot_pct']:g}%, rise {t['rise_time_0_100_s']:g} s (to the final value), peak "
         f"{t['peak_time_s']:g} s, short of the command",
         f"overshoot {e(c1, 'cases.1.overshoot_pct'):.1f}% (fitted: gearbox friction "
         f"{DEFAULT_PARAMS.drive.gearbox_friction_nm:g} N m sliding, breakaway "
         f"{DEFAULT_PARAMS.drive.gearbox_breakaway_ratio:g} times it); rise {e(c1, 'cases.1.rise_time_0_100_s'):.2f} s, peak "
         f"{e(c1, 'cases.1.peak_time_s'):.2f} s; at rest {1000 * abs(final1):.2f} mm "
         f"{'**past**' if final1 > 0 else 'short of'} the command (dead band +/- {1000 * dead:.1f} mm)"),
        ("7.2a cases 2, 3", "- (the linear model: lead compensation, critically damped)",
         f"rise 10-90% {e(c1, 'cases.2.rise_time_s'):.2f} / {e(c1, 'cases.3.rise_time_s'):.2f} s, overshoot "
         f"{e(c1, 'cases.2.overshoot_pct'):.1f} / {e(c1, 'cases.3.overshoot_pct'):.1f}%"),
        ("7.2 steering gain, smooth and carpet", "K = 40, below the oscillation threshold on both",
         "oscillates from K = " + " / ".join(str(e("steering-gain", f"onset_gain.{floor}")) for floor in ("smooth", "carpet"))
         + " (smooth / carpet): K = 40 below both"),
        ("7.2a on carpet", "-", f"case-1 overshoot {e('step-response-carpet', 'cases.1.overshoot_pct'):.1f}%, at rest "
         f"{1000 * e('step-response-carpet', 'cases.1.final_value_m'):.1f} mm (a prediction)"),
        *turn_test_rows(f),
        ("7.2c trapezoid, acceleration 1, velocity 7, 1.5 m", "velocity 7 the drive's top",
         f"peak {e('trapezoidal', 'cases.2.peak_velocity_m_s'):.3f} m/s against the profile's "
         f"{e('trapezoidal', 'cases.2.profile_peak_velocity_m_s'):.3f}; following error on the ramp "
         f"{1000 * e('trapezoidal', 'cases.2.ramp_following_error_m'):.0f} mm (case 2), "
         f"{1000 * e('trapezoidal', 'cases.3.ramp_following_error_m'):.0f} mm (case 3); start delay "
         f"{e('trapezoidal', 'cases.2.start_delay_s'):.2f} / {e('trapezoidal', 'cases.3.start_delay_s'):.2f} s"),
        ("7.2d curvature", "varies with wheel direction (Fig 7.5)",
         f"{min(curvature):+.1f} to {max(curvature):+.1f} degrees per metre round the circle"),
        ("7.3a accuracy", f"short mode down to {100 * thesis.SONAR_SHORT_ERROR_AT_10_CM_M:.2f} cm close in",
         f"{_cm(e('sonar-accuracy', 'short.errors')[1][1])} at 10 cm; within "
         f"{1000 * max(abs(x) for _, x in errors):.1f} mm from 45 cm to 2.5 m, both modes"),
        ("7.3a reach, large painted wall / cardboard", "both modes to 10.5 m on good reflectors; the long mode "
         "steadier on poor ones",
         f"painted: {e('sonar-accuracy', 'reach.painted.short.farthest_m'):g} / "
         f"{e('sonar-accuracy', 'reach.painted.long.farthest_m'):g} m (short / long); cardboard: "
         f"{e('sonar-accuracy', 'reach.cardboard.short.farthest_m'):g} / "
         f"{e('sonar-accuracy', 'reach.cardboard.long.farthest_m'):g} m"),
        ("7.3b crosstalk tests a, b, c", "crosstalk rejected",
         "sensor 2 rejected " + ", ".join(f"{k}: {_pct(e('eeruf-crosstalk', f'{k}.2.rejected_fraction'))}"
                                          for k in "abc")),
        ("7.3b moving, without / with compensation", "compensation cuts rejections; a little above standing",
         "standing " + _pct(e('eeruf-crosstalk', 'by_speed.0.rejection_compensated')) + "; "
         + ", ".join(f"{100 * e('eeruf-crosstalk', f'by_speed.{reg}.speed_m_s'):.0f} cm/s "
                     f"{_pct(e('eeruf-crosstalk', f'by_speed.{reg}.rejection_uncompensated'))} / "
                     f"{_pct(e('eeruf-crosstalk', f'by_speed.{reg}.rejection_compensated'))}" for reg in "1234")),
        ("7.3b standing, 250 ms / 100 ms period", "shorter periods raise rejections (late echoes round the room)",
         "lined room " + " / ".join(_pct(e('eeruf-crosstalk', f'standing_by_period.cardboard.{ms}')) for ms in ("250", "100"))
         + ", painted room " + " / ".join(_pct(e('eeruf-crosstalk', f'standing_by_period.painted.{ms}'))
                                          for ms in ("250", "100"))
         + ": second reflections off diffuse cardboard are too weak to be heard (**differs**)"),
        ("7.4 magnetometer (target)",
         f"T0, Tmax, Tmin of A and B (§7.4); +/-{thesis.MAGNETOMETER_ANGLE_ERROR_DEG:g} degrees",
         f"within {100 * max(counts):.1f}% each; {e('magnetometer', 'max_abs_angle_error_deg'):.2f} degrees"),
    ]
    trap, turn = "trapezoidal", "turn-test"
    pct = lambda x: f"{x:.1f}%"  # noqa: E731
    seconds = lambda x: f"{x:.2f} s"  # noqa: E731
    counts = lambda x: f"{x:.0f}"  # noqa: E731
    mm = lambda x: f"{1000 * x:.1f} mm"  # noqa: E731
    bands = {
        "7.2a case-1 step (target)": [("at rest", c1, ("cases.1.final_value_m",), lambda x: f"{1000 * x:.2f} mm"),
                                       ("dead band +/-", c1, ("cases.1.friction_dead_band_m",), mm)],
        "7.2a cases 2, 3": [("rise 10-90%", c1, ("cases.2.rise_time_s", "cases.3.rise_time_s"), seconds),
                            ("overshoot", c1, ("cases.2.overshoot_pct", "cases.3.overshoot_pct"), pct)],
        "7.2 steering gain, smooth and carpet": [("oscillates from K =", "steering-gain",
                                                  ("onset_gain.smooth", "onset_gain.carpet"), counts)],
        "7.2a on carpet": [("case-1 overshoot", "step-response-carpet", ("cases.1.overshoot_pct",), pct),
                           ("at rest", "step-response-carpet", ("cases.1.final_value_m",), mm)],
        "7.2b turn test, drive loop off": [
            ("frame yaw", turn, tuple(f"loop_off.{floor}.frame_yaw_deg" for floor in TURN_FLOORS),
             lambda x: f"{x:.2f} degrees")],
        "7.2b turn test, cases 1 / 2 / 3": [
            (f"{floor}: at most", turn, tuple(f"cases.{floor}.{c}.max_abs_error_counts" for c in "123"), counts)
            for floor in TURN_FLOORS],
        "7.2c trapezoid, acceleration 1, velocity 7, 1.5 m": [
            ("peak", trap, ("cases.2.peak_velocity_m_s",), lambda x: f"{x:.3f} m/s"),
            ("ramp error", trap, ("cases.2.ramp_following_error_m", "cases.3.ramp_following_error_m"),
             lambda x: f"{1000 * x:.0f} mm"),
            ("start delay", trap, ("cases.2.start_delay_s", "cases.3.start_delay_s"), seconds)],
        "7.2d curvature": [("largest magnitude", "curvature", ("max_abs_curvature_deg_per_m",),
                            lambda x: f"{x:.1f} degrees per metre")],
    }
    rows = [(*row, _band_cell(f, bands[row[0]]) if row[0] in bands else "-") for row in rows]
    return bands_line(f) + _table(("test", "thesis", "twin (seed 0)", "band over the fit's confidence region (`twin bands`)"),
                                  rows)


def chapters_4_5_table(f: Figures) -> list[str]:
    e = f.e
    times = e("ch4-gcs", "times_s")
    last = str(max(times))
    snaps = [e("ch5-basic-map", f"snapshots.{t}.nodes") for t in ("0", "60", "350")]
    twin_snaps = [e("ch5-basic-map", f"twin.snapshots.{t}.nodes") for t in ("0", "60", "350")]
    rows = [
        ("Ch 4 sequential correlation", "a robot's samples strongly correlated, random ones not",
         f"correlation coefficient of x at lag 1: {e('ch4-gcs', 'correlation.robot.x.correlation_coefficient_lag1'):.3f}"
         f" (robot) against {e('ch4-gcs', 'correlation.random.x.correlation_coefficient_lag1'):.3f} (random)"),
        ("Ch 4 remedies", "a shift register and random sampling from a memory bank reduce the distortion",
         f"links crossing the object after {last} s: "
         + ", ".join(f"{name.replace('_', ' ')} {_pct(e('ch4-gcs', f'distortion.{name}.{last}.crossing_fraction'))}"
                     for name in ("random", "robot", "robot_shift_2", "robot_shift_10", "robot_memory_400"))),
        ("§5.5.1 wander and avoid, no active linking", "the map grows round the objects; branches stay unlinked",
         f"{snaps[0]}, {snaps[1]}, {snaps[2]} nodes at 0, 60, 350 s; connectivity "
         f"{e('ch5-basic-map', 'connectivity'):.2f}. On the twin: {', '.join(map(str, twin_snaps))} nodes, "
         f"{e('ch5-basic-map', 'twin.path_length_m'):.1f} m driven, {e('ch5-basic-map', 'twin.collisions')} bumps"),
        ("§5.5.2 active linking every 50 s, the same path", "joins the branches; may add an illegal link",
         f"{e('ch5-active-linking', 'links_added')} links added ({e('ch5-active-linking', 'illegal_links_added')} "
         f"illegal), connectivity {e('ch5-active-linking', 'without_linking.connectivity'):.2f} to "
         f"{e('ch5-active-linking', 'connectivity'):.2f}. On the twin: {e('ch5-active-linking', 'twin.links_added')} "
         "added"),
        ("§5.5.3 A* between two goals, links removed when stuck", "the robot removes the illegal link and re-plans",
         f"{e('ch5-navigation', 'navigation.reached_goals')} of {e('ch5-navigation', 'navigation.goals')} legs "
         f"reached; {len(e('ch5-navigation', 'navigation.removed_links'))} links removed"),
        ("§5.5.4 maze, delta 40 cm", "coverage-directed search maps the maze, then A* to the bottom left",
         f"{'complete' if e('ch5-maze', 'map_complete') else 'not complete'} in "
         f"{e('ch5-maze', 'exploration_time_s'):.0f} s ({e('ch5-maze', 'nodes')} nodes; "
         f"{_pct(e('ch5-maze', 'free_space_within_2_delta'))} of the free space within 2 delta of a node), then A* "
         f"{e('ch5-maze', 'navigation.path_length_m'):.1f} m, "
         f"{'reached' if e('ch5-maze', 'navigation.reached_goal') else 'NOT reached'}, "
         f"{e('ch5-maze', 'navigation.collisions')} collisions"),
    ]
    return _table(("simulation", "thesis", "2-D simulator"), rows)


def compare_table(f: Figures) -> list[str]:
    def cells(side: str) -> tuple[str, ...]:
        g = lambda key: f.e("compare-2d-twin", f"{side}.{key}")  # noqa: E731
        return (f"{g('nodes')}, {g('links')}, {g('coverage'):.2f}", f"{g('path_length_m'):.1f} m",
                _cm(g("final_odometric_error_m")), _pct(g("valid_reading_fraction")))

    a, b = cells("sim2d"), cells("twin")
    labels = ("nodes, links, coverage", "path driven", "odometric error at the end", "readings valid (EERUF)")
    seconds = f.e("compare-2d-twin", "sim2d.sim_time_s")
    return _table((f"after {seconds:.0f} s", "2-D simulator", "3-D twin"),
                  [(label, x, y) for label, x, y in zip(labels, a, b)])


def _navigation(f: Figures, name: str) -> str:
    g = lambda key: f.e(name, key)  # noqa: E731

    def run(key: str, label: str) -> str:
        collision = g(f"{key}.collision_visit")
        ending = ("no collision" if collision is None else f"a collision at visit {collision}"
                  + (", which ended it" if g(f"{key}.ended_by") == "collision" else ""))
        if g(f"{key}.ended_by") == "time limit":
            ending += "; the run's time limit ended it short of its visit budget"
        if g(f"{key}.ended_by") == "stalled":
            ending += f"; stopped after {STALL_S:.0f} s without a visit"
        return (f"{label}: {g(f'{key}.visits')} visits, largest error {_cm(g(f'{key}.max_estimated_error_m'))} seen "
                f"at the nodes (|S_e|), {_cm(g(f'{key}.max_true_error_m'))} and "
                f"{g(f'{key}.max_true_angle_error_deg'):.1f} degrees true, {ending}")

    return run("without_correction", "without correction") + "; " + run("with_correction", "with K = 0.5")


def chapter_8_table(f: Figures) -> list[str]:
    e = f.e
    rows = []
    for kind, thesis_says in (("translation", "corrections halve the error each visit"),
                              ("rotation", "the accumulated angular correction climbs to the turn"),
                              ("both", "both corrected")):
        name = f"resync-{kind}"
        settle = e(name, "visits_to_settle")
        rows.append((f"8.2 resync, {kind}", thesis_says,
                     f"first correction after the disturbance {_cm(e(name, 'first_correction.correction_x_m'))}, "
                     f"{_cm(e(name, 'first_correction.correction_y_m'))}, "
                     f"{e(name, 'first_correction.correction_theta_deg'):.1f} degrees; "
                     f"{e(name, 'accumulated_theta_after_5_deg'):.1f} degrees accumulated by the 5th visit after; "
                     + (f"back within 5 cm and 3 degrees {settle} visits after" if settle else "never back within 5 cm")
                     + f"; final true error {_cm(e(name, 'final_true_error_m'))}, "
                     f"{e(name, 'final_true_error_deg'):.1f} degrees"))
    for variant in ("rect", "circle"):
        m, n = f"behaviour-mapping-{variant}", f"behaviour-navigation-{variant}"
        rows.append((f"8.3 behaviour mapping, {variant}", "the map grows, coverage tails off",
                     f"{e(m, 'nodes')} nodes, {e(m, 'links')} links, coverage {e(m, 'coverage'):.2f} in "
                     f"{e(m, 'sim_time_s'):.0f} s, {e(m, 'collisions')} collisions"))
        rows.append((f"8.3 navigation on that map, {variant}", "errors grow without correction, stay bounded with it",
                     _navigation(f, n)))
    a = "active-linking"
    rows.append(("8.3 active linking on the circle map", "unconnected branches linked",
                 f"{e(a, 'nodes')} nodes in {e(a, 'components_before')} piece(s); {e(a, 'links_added')} links added "
                 f"({e(a, 'illegal_links_added')} illegal)"))
    for variant in ("rect", "circle"):
        s = f"mesh-search-{variant}"
        rows.append((f"8.4 mesh search, {variant} ({100 * e(s, 'spacing_m'):.0f} cm, clearance "
                     f"{100 * e(s, 'clearance_m'):.0f} cm)",
                     "the search maps until no potential vertex remains; navigation collision free",
                     f"{'complete' if e(s, 'complete') else 'not complete'} in {e(s, 'sim_time_s'):.0f} s: "
                     f"{e(s, 'nodes')} nodes, {e(s, 'triangles')} triangles, {e(s, 'object_in_the_way')} vertices "
                     f"object-in-the-way, {e(s, 'mapping_collisions')} collisions; retracing: " + _navigation(f, s)))
    for path in ("triangle", "square"):
        name = f"drift-budget-{path}"
        cells = []
        for cause in ("all causes", "no misalignment", "stiff belts", "no slip", "no gyration", "no load following",
                      "none"):
            per_m = e(name, f"runs.{path}: {cause}.position_error_per_m")
            cells.append(f"{cause}: diverged" if per_m is None else
                         f"{cause}: {100 * per_m:.2f} cm/m, {e(name, f'runs.{path}: {cause}.heading_error_deg_per_m'):.3f} deg/m")
        rows.append((f"drift budget, {path}, without correction (switched off in turn)",
                     "misalignment, belt stretch, wheel slip and the frame's gyration make the drift (§7.2d, §7.2b)",
                     "; ".join(cells)))
    return _table(("experiment", "thesis", "twin"), rows)


# the figures of each Chapter 8 experiment the README's distribution table shows (the report has all)
DISTRIBUTED_FIGURES = ("nodes", "coverage", "collisions", "mapping_collisions", "links_added", "final_true_error_m",
                       "visits_to_settle", "without_correction.visits", "without_correction.max_estimated_error_m",
                       "without_correction.max_true_error_m", "with_correction.visits",
                       "with_correction.max_estimated_error_m", "with_correction.max_true_error_m")


def _figure_value(name: str, value: float) -> str:
    """A distributed figure as the README shows it: distances in cm, coverage to 2 places."""
    if name.endswith("_m"):
        return f"{100 * value:.1f} cm"
    return f"{value:.2f}" if name == "coverage" else f"{value:g}"


def _suite_order(name: str) -> tuple[int, str]:
    """Chapter 8's experiments in the suite's order (the file's keys are sorted)."""
    names = SUITE.names(8)
    return (names.index(name), name) if name in names else (len(names), name)


def _hours(seconds: float) -> str:
    hours, minutes = divmod(round(seconds / 60), 60)
    return f"{hours} h {minutes:02d} min"


def chapter_8_distributions_table(f: Figures) -> list[str]:
    header = ("experiment", "figure", "seed 0", "median", "interquartile range", "min to max", "moved most by (rho)")
    if f.full is None:
        return _table(header, [("-", "no results/distributions.json: `twin reproduce --full` writes it",
                                "-", "-", "-", "-", "-")])
    p, run = f.full["provenance"], f.full["run"]
    commit = (p.get("git_commit") or "no git")[:10] + (" (with local changes)" if p.get("git_dirty") else "")
    lines = [f"From `twin reproduce --full` at commit {commit}, {f.full['written_utc'][:10]}: {run['seeds']} seeds "
             f"and {run['hypercube_samples']} hypercube points per experiment, {run['runs']} runs (made at "
             f"{', '.join(run['runs_commits'])}) whose own clocks "
             f"add up to {_hours(run['runs_wall_s'])}, about {_hours(run['runs_wall_s'] / run['jobs'])} with "
             f"{run['jobs']} at a time (`results/distributions.json`).", ""]
    rows = []
    found = f.full["distributions"]
    for name, d in sorted(found.items(), key=lambda item: _suite_order(item[0])):
        label = (f"{name} ({d['seeded_complete']}/{d['seeded_runs']} seeds, "
                 f"{d['hypercube_complete']}/{d['hypercube_runs']} points)")
        for figure in DISTRIBUTED_FIGURES:
            v = d["figures"].get(figure)
            if v is None:
                continue
            show = lambda x: "-" if x is None else _figure_value(figure, x)  # noqa: E731
            rows.append((label, figure, show(v["seed_0"]), show(v["median"]), f"{show(v['q25'])} to {show(v['q75'])}",
                         f"{show(v['min'])} to {show(v['max'])}", moved_most_text(v)))
            label = ""
        for figure, c in d.get("collisions", {}).items():
            rows.append((label, figure, seed_0_visit_text(c), collision_text(c), "-", "-", "-"))
            label = ""
    return lines + _table(header, rows)


TABLES: dict[str, Callable[[Figures], list[str]]] = {
    "provenance": lambda f: provenance_line(f.summary),
    "model": model_table,
    "design": design_table,
    "calibration": calibration_table,
    "chapter-7": chapter_7_table,
    "chapters-4-5": chapters_4_5_table,
    "compare-2d-twin": compare_table,
    "chapter-8": chapter_8_table,
    "chapter-8-distributions": chapter_8_distributions_table,
}


def render(readme: str, summary: dict, full: dict | None = None, bands: dict | None = None) -> str:
    """The README with every table block rendered from ``summary`` (and `--full`'s ``full``,
    `twin bands`'s ``bands``)."""
    figures = Figures(summary, full, bands)
    unknown = [m["name"] for m in BLOCK.finditer(readme) if m["name"] not in TABLES]
    if unknown:
        raise KeyError(f"the README names tables no renderer knows: {unknown}; known: {', '.join(TABLES)}")
    return BLOCK.sub(lambda m: m.group(1) + "\n".join(TABLES[m["name"]](figures)) + "\n" + m.group(4), readme)


def differing_tables(readme: str, summary: dict, full: dict | None = None, bands: dict | None = None) -> list[str]:
    rendered = {m["name"]: m["body"] for m in BLOCK.finditer(render(readme, summary, full, bands))}
    return [m["name"] for m in BLOCK.finditer(readme) if m["body"] != rendered[m["name"]]]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reports.readme", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a table differs from the summary")
    parser.add_argument("--summary", type=Path, default=SUMMARY)
    parser.add_argument("--distributions", type=Path, default=DISTRIBUTIONS,
                        help="`twin reproduce --full`'s distributions.json (its table says so where it is missing)")
    parser.add_argument("--bands", type=Path, default=BANDS,
                        help="`twin bands`'s bands.json (the Chapter 7 table's band cells say so where it is missing)")
    parser.add_argument("--readme", type=Path, default=README)
    args = parser.parse_args(argv)
    try:
        summary = json.loads(args.summary.read_text())
        full = json.loads(args.distributions.read_text()) if args.distributions.exists() else None
        bands = read_bands(args.bands)
    except (OSError, ValueError) as error:
        print(f"reports.readme: error: cannot read {args.summary}, {args.distributions} or {args.bands}: {error} "
              "(run it from "
              "the project's checkout, or name the files)", file=sys.stderr)
        return 2
    try:
        readme = args.readme.read_text()
    except OSError as error:
        print(f"reports.readme: error: cannot read {args.readme} ({error.strerror}): run it from the project's "
              "checkout or name the file with --readme", file=sys.stderr)
        return 2
    if args.check:
        differing = differing_tables(readme, summary, full, bands)
        if differing:
            print(f"reports.readme: the README's tables {differing} differ from {args.summary}; "
                  "run `python -m reports.readme`", file=sys.stderr)
            return 1
        return 0
    args.readme.write_text(render(readme, summary, full, bands))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
