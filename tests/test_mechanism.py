"""The drive mechanism behaves as the real one does (robot.md §6.3), from the physics alone."""

import math

import numpy as np
import pytest

from model.arenas import Arena, Bump
from model.params import DEFAULT_PARAMS
from model.scene import load_scene
from tests.support import Rig, bare_scene, wrap

TURN_TIME_S = 4.0


def turn_on_the_spot(floor: str, params=DEFAULT_PARAMS) -> dict[str, float]:
    """Hold the drive shaft, steer the wheels through 360 degrees; report what moved."""
    rig = Rig(bare_scene("open", floor, params))
    rig.settle()
    xy0, yaw0, odo0 = rig.xy(), rig.yaw(), rig.odometry_distance_m()
    wheels0 = [rig.q(f"wheel_{k}") for k in (1, 2, 3)]
    steer0 = rig.q("steer_1")
    start = rig.q("steer_motor") / params.steering.gear_ratio
    rate = 2 * math.pi / TURN_TIME_S
    for i in range(int((TURN_TIME_S + 0.5) / rig.dt)):
        t = i * rig.dt
        moving = t < TURN_TIME_S
        rig.steer_wheels_to(start + rate * min(t, TURN_TIME_S), rate if moving else 0.0)
        rig.hold_drive()
        rig.step()
    return {
        "steer_deg": math.degrees(rig.q("steer_1") - steer0),
        "yaw_deg": math.degrees(wrap(rig.yaw() - yaw0)),
        "moved_mm": 1000 * float(np.linalg.norm(rig.xy() - xy0)),
        "odometry_mm": 1000 * (rig.odometry_distance_m() - odo0),
        "wheel_revs": [(rig.q(f"wheel_{k}") - w0) / (2 * math.pi) for k, w0 in zip((1, 2, 3), wheels0)],
    }


@pytest.mark.parametrize("floor", ["smooth", "tile"])
def test_turn_on_the_spot_keeps_the_chassis_still_and_registers_no_odometry(floor):
    result = turn_on_the_spot(floor)
    assert abs(result["steer_deg"] - 360) < 1.0, result
    assert abs(result["yaw_deg"]) < 0.5, result
    assert result["moved_mm"] < 2.0, result
    assert abs(result["odometry_mm"]) < 2.0, result
    for revs in result["wheel_revs"]:
        assert abs(revs - 1.0) < 0.01, result  # the planetary train rolls each wheel one revolution


def drive_straight(direction_deg: float, params=DEFAULT_PARAMS, floor: str = "tile",
                   torque_nm: float = 0.08, seconds: float = 2.0) -> dict[str, float]:
    """Steer to ``direction_deg`` (chassis frame), then drive with a constant motor torque
    ``torque_nm`` beyond the gearbox's breakaway friction (it then slides at the lower level)."""
    rig = Rig(bare_scene("open", floor, params))
    target = math.radians(direction_deg)
    for _ in range(int(1.0 / rig.dt)):
        rig.steer_wheels_to(target)
        rig.hold_drive()
        rig.step()
    xy0, yaw0, odo0 = rig.xy(), rig.yaw(), rig.odometry_distance_m()
    for _ in range(int(seconds / rig.dt)):
        rig.steer_wheels_to(target)
        rig.set_torque("drive_motor", params.drive.gearbox_breakaway_nm + torque_nm)
        rig.step()
    travel = rig.xy() - xy0
    return {
        "distance_m": float(np.linalg.norm(travel)),
        "heading_deg": math.degrees(math.atan2(travel[1], travel[0])),
        "yaw_deg": math.degrees(wrap(rig.yaw() - yaw0)),
        "odometry_m": rig.odometry_distance_m() - odo0,
    }


@pytest.mark.parametrize("direction_deg", [0, 45, 90, 135, 180, 225, 270, 315])
def test_straight_drive_follows_the_wheels_and_odometry_matches_ground_truth(direction_deg):
    result = drive_straight(direction_deg)
    assert result["distance_m"] > 0.2, result
    assert abs(wrap(math.radians(result["heading_deg"] - direction_deg))) < math.radians(1.0), result
    # Only the 0.24/0.48-degree misalignment turns the chassis: a few degrees per metre at most.
    assert abs(result["yaw_deg"]) < 2.5 * result["distance_m"], result
    assert abs(result["odometry_m"] / result["distance_m"] - 1.0) < 0.01, result


def test_aligned_wheels_drive_without_turning_the_chassis():
    aligned = DEFAULT_PARAMS.with_changes(steering={"misalignment_deg": (0.0, 0.0, 0.0)})
    misaligned = drive_straight(90, DEFAULT_PARAMS)
    straight = drive_straight(90, aligned)
    assert abs(straight["yaw_deg"]) < 0.25 * straight["distance_m"], straight
    assert abs(straight["yaw_deg"]) < abs(misaligned["yaw_deg"]), (straight, misaligned)


def test_driving_forward_spins_the_drive_motor_forward():
    result = drive_straight(0, torque_nm=0.05, seconds=1.0)
    assert result["odometry_m"] > 0
    assert abs(result["heading_deg"]) < 1.0


def test_sprung_odometry_wheel_stays_on_the_floor_over_a_bump():
    bump_height = 0.003
    arena = Arena("bump", "open floor with a 3 mm bump across the path",
                  bumps=(Bump("bump", (0.25, 0.0), bump_height, length_m=1.0, axis_deg=90.0),))
    rig = Rig(bare_scene(arena, "tile"))
    o = DEFAULT_PARAMS.odometry
    low, high = -o.travel_down_m, o.travel_up_m
    forces, slides = [], []
    for i in range(int(5.5 / rig.dt)):
        rig.steer_wheels_to(0.0)
        if i * rig.dt < 0.3:
            rig.hold_drive()
        else:
            rig.servo("drive_motor", 0.0, 0.1 / (0.03 * 2), 0.0, 2.0)  # about 10 cm/s
        rig.step()
        if i * rig.dt >= 0.3:  # after settling on the floor at rest
            forces.append(rig.data.sensor("odometry_contact").data[0])
            slides.append(rig.q("odometry_slide"))
    assert rig.xy()[0] > 0.4, "the robot should have crossed the bump"
    forces, slides = np.array(forces), np.array(slides)
    assert forces.min() > 0.5, f"odometry wheel lost contact: min normal force {forces.min():.3f} N"
    assert slides.max() - slides.min() > 0.5 * bump_height, "the wheel should ride up the bump on its spring"
    assert low < slides.min() and slides.max() < high, "the slide must stay inside its travel"


def test_head_turns_through_its_range_and_stops_at_its_limits():
    rig = Rig(bare_scene("open", "tile"))
    half_range = math.radians(DEFAULT_PARAMS.head.range_deg) / 2
    rotor_speed = 10 * math.radians(90.0)  # the head at 90 degrees a second, well within a stepper's reach
    seen = []
    for direction in (1.0, -1.0):
        for _ in range(int(4.5 / rig.dt)):
            # A velocity servo within the stepper's torque: it pushes against the stop once there.
            rig.servo("head_motor", 0.0, direction * rotor_speed, 0.0, 0.002)
            rig.hold_drive()
            rig.steer_wheels_to(0.0)
            rig.step()
            seen.append(rig.q("head"))
        assert abs(abs(rig.q("head")) - half_range) < math.radians(1.0)
    seen = np.array(seen)
    assert math.degrees(seen.max() - seen.min()) == pytest.approx(DEFAULT_PARAMS.head.range_deg, abs=2.0)
    assert seen.max() < half_range + math.radians(1.0) and seen.min() > -half_range - math.radians(1.0)
    # The rigid 10:1 belt: the stepper rotor turned ten times the head.
    assert rig.q("head_motor") == pytest.approx(10 * rig.q("head"), abs=0.05)


def test_backlash_lets_the_motor_turn_before_the_wheels_follow():
    """With backlash (a dead zone in the drive belts' coupling) the drive shafts lag the motor by
    up to half the play; without it they follow it exactly (2:1, §6.3)."""
    def shaft_lag(backlash_deg: float) -> float:
        params = DEFAULT_PARAMS.with_changes(drive={"backlash_deg": backlash_deg})
        rig = Rig(bare_scene("open", "tile", params))
        for _ in range(int(0.6 / rig.dt)):
            rig.steer_wheels_to(0.0)
            rig.servo("drive_motor", math.radians(1.0), 0.0, 30.0, 0.3)  # turn the motor shaft 1 degree
            rig.step()
        return math.degrees(2.0 * rig.q("drive_motor") - rig.q("drive_shaft_1"))

    assert abs(shaft_lag(0.0)) < 0.05
    lag = shaft_lag(6.0)
    assert 0.5 < lag <= 3.0 + 0.2  # the shaft has taken up part of the play but not more than half of it
