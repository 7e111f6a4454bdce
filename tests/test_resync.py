"""§8.2 on the twin (shortened: 9 visits, the disturbance after the 3rd): the map pulls the
estimate back onto the world after the robot is moved and turned unseen."""

import csv
import math

import pytest

from experiments.context import ExperimentContext
from experiments.runner import run_experiment
from experiments.suite.drift_budget import drive_path


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for kind in ("translation", "rotation"):
        path = tmp_path_factory.mktemp(kind)
        out[kind] = (path, run_experiment(f"resync-{kind}", path, quick=True, rerun=False, progress=False))
    return out


def test_before_the_disturbance_the_map_and_the_odometry_agree(runs):
    """Before the hand moves the robot, the corrections are the base's own drift (its frame
    gyrates about a degree a lap as it steers): a tenth of the disturbances' 50 cm and 45 degrees."""
    for _, m in runs.values():
        before = m.visits[:m.disturbed_after_visit]
        assert all(abs(v.correction_x_m) < 0.025 and abs(v.correction_y_m) < 0.025 for v in before)
        assert all(abs(v.correction_theta_deg) < 2.5 for v in before)
        assert all(v.true_error_m < 0.03 for v in before)


def test_a_translation_is_corrected_by_half_at_each_visit(runs):
    path, m = runs["translation"]
    assert (m.disturbance.x_m, m.disturbance.y_m, m.disturbance.theta_deg) == (0.5, 0.5, 0.0)
    first = m.visits[m.disturbed_after_visit]
    # K_xy = 0.5 of a 50 cm error in x and in y (to first order: the node's ranges see it)
    assert first.correction_x_m == pytest.approx(0.25, abs=0.06)
    assert first.correction_y_m == pytest.approx(0.25, abs=0.06)
    errors = [v.true_error_m for v in m.visits[m.disturbed_after_visit:]]
    assert errors[0] > 0.25 and m.final_true_error_m < 0.05 and m.final_true_error_m < errors[0] / 5
    assert m.collisions == 0
    rows = list(csv.DictReader(open(path / "visits.csv")))
    assert len(rows) == len(m.visits) == 9
    assert (path / "corrections.png").stat().st_size > 10_000


def test_a_turn_is_found_by_the_magnetometer_and_cancelled(runs):
    _, m = runs["rotation"]
    first = m.visits[m.disturbed_after_visit]
    assert first.correction_theta_deg == pytest.approx(22.5, abs=3.0)  # K_theta = 0.5 of 45 degrees
    # the corrections add up to the turn beside those of the base's own drift on the same path
    # (the translation's run: the same laps, no turn)
    accumulated = m.visits[-1].accumulated_correction_theta_deg
    own_drift = runs["translation"][1].visits[-1].accumulated_correction_theta_deg
    assert accumulated - own_drift == pytest.approx(45.0, abs=4.0)
    assert m.final_true_error_deg < 4.0 and m.final_true_error_m < 0.06


def test_the_robot_is_displaced_without_the_encoders_seeing_it():
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="open", seed=0))
    twin.run_for(0.2)
    counts = (twin.hardware.drive_chip.actual_position, twin.hardware.steer_chip.actual_position)
    x0, y0 = twin.experimenter.truth.xy
    twin.experimenter.displace_robot(0.5, -0.2, math.radians(30))
    twin.run_for(0.3)
    x, y = twin.experimenter.truth.xy
    assert (x - x0, y - y0) == pytest.approx((0.5, -0.2), abs=0.005)
    assert math.degrees(twin.experimenter.truth.yaw) == pytest.approx(30.0, abs=0.5)
    assert abs(twin.hardware.drive_chip.actual_position - counts[0]) <= 2 and abs(twin.hardware.steer_chip.actual_position - counts[1]) <= 2
    assert (twin.robot.odometry.x_m, twin.robot.odometry.y_m) == pytest.approx((0.0, 0.0), abs=0.002)


def test_the_drift_budget_switches_the_spin_resistances_causes_off():
    """Once round the triangle on the tile: with the spin resistance on the shafts (no gyration)
    the heading drifts less than on the patches, but the gyration is the smaller part, the tyres'
    grip holding the frame (measured 0.355 against 0.411 degrees per metre); the patches at the
    load at rest (no load following) change it, a little (0.700 against 0.693 degrees)."""
    context = ExperimentContext(out_dir=None, rerun=False, progress=False)
    runs = {cause: drive_path(context, "triangle", cause, 1) for cause in ("all causes", "no gyration", "no load following")}
    assert all(d.visits == 4 for d in runs.values())
    gyration = runs["all causes"].heading_error_deg_per_m - runs["no gyration"].heading_error_deg_per_m
    assert 0 < gyration < 0.5 * runs["all causes"].heading_error_deg_per_m
    assert abs(runs["no load following"].heading_error_deg - runs["all causes"].heading_error_deg) > 0.001


def test_the_drift_budget_switches_the_causes_off(tmp_path):
    """Without correction round the triangle: with every cause off the heading barely drifts;
    with all on the misaligned wheels turn the chassis (§7.2d)."""
    from experiments.runner import run_experiment

    r = run_experiment("drift-budget-triangle", tmp_path, quick=True, rerun=False, progress=False)
    all_on, all_off = r.runs["triangle: all causes"], r.runs["triangle: none"]
    assert all_on.visits == all_off.visits == 4 and all_on.distance_m > 1.5
    assert all_on.heading_error_deg_per_m > 2 * all_off.heading_error_deg_per_m
    assert all_on.position_error_per_m == pytest.approx(all_on.position_error_m / all_on.distance_m)
