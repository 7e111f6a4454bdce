"""The sensors from the physics: sonar, EERUF, magnetometer, encoders, bumpers."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from experiments.suite.eeruf_crosstalk import room
from twin.sensors.sonar import Arrivals, SonarParams, scatter_pattern

from model.arenas import CARDBOARD, PAINTED, Arena, target_wall_arena
from model.scene import load_scene
from twin.sensors.eeruf import fire_offsets_s
from twin.sensors.magnetometer import SENSOR_A, SENSOR_B, Magnetometer
from twin.sensors.sonar import SonarArray

def wall_in_front(distance_m: float, angle_deg: float = 0.0, surface=CARDBOARD) -> Arena:
    return target_wall_arena(distance_m, angle_deg, surface)


def read_sensor_1(arena: Arena, mode: str, seed: int = 0):
    scene = load_scene(arena, "tile")
    data = scene.make_data()
    sonar = SonarArray(scene.model, seed=seed)
    arrivals = sonar.burst(data, 0, 0.0)
    return sonar.reading(0, 0.0, arrivals, mode)


@pytest.mark.parametrize("mode", ["long", "short"])
@pytest.mark.parametrize("distance", [0.8, 1.5, 2.5])
def test_sonar_reads_a_wall_at_normal_incidence_within_a_centimetre(mode, distance):
    reading = read_sensor_1(wall_in_front(distance), mode)
    assert reading.range_m is not None
    assert abs(reading.range_m - distance) < 0.01, reading


def test_short_mode_reads_short_close_up_and_long_mode_cannot_see_close():
    close = [read_sensor_1(wall_in_front(d), "short").range_m - d for d in (0.12, 0.2, 0.3)]
    assert all(-0.02 < e < 0.0 for e in close), close  # Fig 7.6: at most -1.55 cm, growing closer in
    assert close[0] < close[-1]
    assert read_sensor_1(wall_in_front(0.3), "long").range_m is None  # inside the 2.38 ms blanking
    assert read_sensor_1(wall_in_front(0.45), "long").range_m == pytest.approx(0.45, abs=0.01)


def test_minimum_ranges_follow_the_blanking():
    sonar = SonarArray(load_scene().model)
    assert sonar.minimum_range_m("long") == pytest.approx(0.40, abs=0.015)  # §7.3: about 40 cm
    # BINH at 0.4 ms and the transducer's ring-down: nothing closer than about 8 cm is ever
    # reported (§7.3: minimum 10 cm, "about 7 cm at best")
    assert 0.07 < sonar.minimum_range_m("short") < 0.1
    too_close = read_sensor_1(wall_in_front(0.03), "short").range_m
    assert too_close is None or too_close >= sonar.minimum_range_m("short") - 0.001
    assert read_sensor_1(wall_in_front(0.10), "short").range_m == pytest.approx(0.10, abs=0.02)  # §7.3: 10 cm


def test_smooth_wall_at_steep_incidence_returns_no_echo_cardboard_does():
    painted = read_sensor_1(wall_in_front(1.2, 40.0, PAINTED), "long")
    cardboard = read_sensor_1(wall_in_front(1.2, 40.0, CARDBOARD), "long")
    assert painted.range_m is None  # specular: the burst is thrown away
    assert cardboard.range_m is not None  # rough for gamma < 73 degrees: scatters back
    # an oblique wall reads the nearest part of the beam's footprint, a little short of the axis
    assert 1.0 < cardboard.range_m < 1.2
    # and a painted wall square on does echo
    # (a specular echo is stronger than the cardboard the ranging was calibrated on: it crosses
    # the threshold earlier in its rise and reads about a centimetre short)
    assert read_sensor_1(wall_in_front(1.2, 0.0, PAINTED), "long").range_m == pytest.approx(1.2, abs=0.02)


def test_sonar_beam_is_the_piston_pattern():
    from twin.sensors.sonar import SonarParams, piston_directivity

    p = SonarParams()
    theta = np.radians([0.0, 6.0, 12.6])
    d = piston_directivity(theta, p)
    assert d[0] == pytest.approx(1.0)
    assert 0.2 < d[1] < 0.8
    assert abs(d[2]) < 0.02  # the first null, 12.6 degrees at 50 kHz


def run_rig(test: str, rounds: int = 10):
    from experiments.suite.eeruf_crosstalk import run_rig as rig

    return rig(test, rounds, period_s=0.2)


def test_eeruf_crosstalk_arises_from_the_physics_and_is_rejected():
    rounds = run_rig("b")
    sensor_2 = [r.ranges_m[1] for r in rounds]
    assert all(r is not None for r in sensor_2)  # it hears sensor 1's burst off the card
    assert {round(r, 1) for r in sensor_2} == {2.0, 3.1}  # at a different delay in periods a and b
    assert not any(r.valid[1] for r in rounds[1:])  # so every reading is rejected
    assert all(r.ranges_m[0] is None for r in rounds)  # sensor 1's own echo is thrown away


@pytest.mark.parametrize("test", ["a", "c"])
def test_eeruf_rejects_nothing_without_a_crosstalk_path(test):
    rounds = run_rig(test)
    for r in rounds[1:]:
        assert r.valid[0] and r.valid[1]
        assert r.ranges_m[0] == pytest.approx(1.998, abs=0.02)  # a smooth card: specular, reads ~1 cm short


def test_firing_table_scales_with_the_period():
    a = fire_offsets_s(0.2, "a")
    b = fire_offsets_s(0.25, "b")
    assert a[0] == pytest.approx(0.024) and a[7] == pytest.approx(0.199)  # sensors.md T_fire,a
    assert b[3] == pytest.approx(0.075 * 1.25) and b[7] == pytest.approx(0.177 * 1.25)


def head_sweep(mag: Magnetometer) -> tuple[np.ndarray, np.ndarray]:
    """Counts over the head's 315 degrees at every 0.75-degree step, and the angle error of the
    field recovered with the thesis's calibration (the count law's exact inverse)."""
    angles = np.radians(np.arange(-157.5, 157.5, 0.75))
    counts = np.array([mag.counts(mag.field_in_head(0.3, 0.2, a, k)) for k, a in enumerate(angles)])

    from twin.sensors.magnetometer import THESIS_COEFFICIENTS, field_from_counts

    def field(sensor, t):
        return field_from_counts(t, sensor, THESIS_COEFFICIENTS[sensor.name])

    measured = np.arctan2(field(SENSOR_B, counts[:, 1]), field(SENSOR_A, counts[:, 0]))
    world = mag.lab_field(0.3, 0.2)
    true = math.atan2(world[1], world[0]) - angles
    return counts, np.degrees((measured - true + np.pi) % (2 * np.pi) - np.pi)


def test_magnetometer_counts_span_the_thesis_figures_and_undulate_every_four_steps():
    from twin.sensors.magnetometer import MagnetometerParams

    counts, error = head_sweep(Magnetometer((0.5, 0.0), seed=1))
    for sensor, column in ((SENSOR_A, counts[:, 0]), (SENSOR_B, counts[:, 1])):
        assert column.max() == pytest.approx(sensor.max_counts, rel=0.03)  # §7.4: T0, Tmax, Tmin
        assert column.min() == pytest.approx(sensor.min_counts, rel=0.03)
    assert np.abs(error).max() < 2.5  # §7.4: +/-2 degrees after calibration

    def four_step_part(e):  # what a moving average over one 4-step cycle removes
        return e[2:-2] - np.convolve(e, np.ones(4) / 4, mode="same")[2:-2]

    undulation = four_step_part(error).std()
    _, quiet = head_sweep(Magnetometer((0.5, 0.0), MagnetometerParams(stepper_field_oe=0.0), seed=1))
    assert undulation > 0.5  # the stepper's four electrical states (§7.4)
    assert four_step_part(quiet).std() < 0.2 * undulation


def test_thesis_calibration_maps_its_three_points():
    from twin.sensors.magnetometer import THESIS_COEFFICIENTS, field_from_counts

    for sensor in (SENSOR_A, SENSOR_B):
        c = THESIS_COEFFICIENTS[sensor.name]
        assert field_from_counts(sensor.zero_field_counts, sensor, c) == pytest.approx(0.0, abs=5e-3)  # the printed coefficients are rounded
        assert field_from_counts(sensor.max_counts, sensor, c) == pytest.approx(0.5, abs=5e-3)
        assert field_from_counts(sensor.min_counts, sensor, c) == pytest.approx(-0.5, abs=5e-3)


def test_bumper_contact_latches_and_stops_the_drive():
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="rectangle", start_pose=(0.85, 0.0, 0.0)))
    counts = round(0.5 * twin.params.odometry.counts_per_m)
    twin.hardware.drive.move_to(counts)  # towards the east wall, 18 cm beyond the bumper's reach
    twin.run_for(3.0)
    assert twin.robot.collision_bits & 0b1  # bumper 1 faces +x
    assert twin.hardware.drive.read_status().limit_triggered
    assert twin.hardware.drive_chip.motor_command == 0
    x = twin.experimenter.truth.xy[0]
    assert x < 1.23 - 0.19  # stopped at the wall
    twin.robot.clear_collision()
    assert not twin.hardware.drive.read_status().limit_triggered


def test_the_scatter_pattern_is_cosine_weighted_over_the_hemisphere():
    d = scatter_pattern(400)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0) and (d[:, 2] > 0).all()
    assert d[:, 2].mean() == pytest.approx(2 / 3, abs=0.01)  # cos-weighted: E[cos] = 2/3
    assert np.abs(d[:, :2].mean(axis=0)).max() < 0.02  # no azimuth preferred
    assert scatter_pattern(0).shape == (0, 3)


def test_a_second_reflection_brings_back_what_a_smooth_room_throws_away():
    """A painted (specular) corner: the first reflection sends the burst away, the second (the
    corner's other wall) brings it back, later than any first echo; on cardboard it is far weaker."""
    def burst(surface: str, rays: int):
        scene = load_scene(room(surface), "tile")
        data = scene.make_data()
        mujoco.mj_forward(scene.model, data)
        sonar = SonarArray(scene.model, dataclasses.replace(SonarParams(), second_bounce_rays=rays))
        return Arrivals.concatenate([sonar.burst(data, k, 0.0) for k in range(8)])  # every sensor in turn

    first, both = burst("painted", 0), burst("painted", 12)
    assert len(both) > len(first)
    late = both.path_m > (first.path_m.max() if len(first) else 0.0) + 0.1
    assert late.any() and both.intensity[late].max() > 0
    rough = burst("cardboard", 12)
    rough_first = burst("cardboard", 0)
    twice = rough.path_m > rough_first.path_m.max() + 0.1
    assert rough.intensity[twice].sum() < 0.1 * rough_first.intensity.sum()
