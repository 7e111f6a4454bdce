"""The emulated chips drive the MuJoCo robot through its motor models (torque, never position)."""

import math

import mujoco
import numpy as np
import pytest

from controllers.hctl1100 import ALIGN_SAMPLES, HCTL1100, State
from controllers.host_api import MotionController
from controllers.design import friction_dead_band_m
from controllers.motors import DCMotor, HBridge
from controllers.stepper import StepperMotor
from model.scene import load_scene, chassis_yaw
from tests.support import assert_no_warnings


class ChipRig:
    """Both chips, the DC motor and the steering stepper on the scene, chips sampled every
    second physics step (2.048 ms); the encoders quantised as the chips see them."""

    def __init__(self, case: str = "2"):
        self.scene = load_scene("open", "tile")
        self.model, self.data = self.scene.model, self.scene.make_data()
        p = self.scene.params
        self.steer_chip, self.drive_chip = HCTL1100("steering"), HCTL1100("drive")
        self.steering, self.drive = MotionController(self.steer_chip), MotionController(self.drive_chip)
        self.steering.initialise_stepper(align=True)
        self.drive.initialise(case)
        self.stepper, self.motor, self.bridge = StepperMotor(p.stepper), DCMotor.from_params(p), HBridge.from_params(p)
        self.counts_per_rad_steer = p.steering.encoder_counts_per_rev / (2 * math.pi)
        self.counts_per_rad_odometry = p.odometry.rolling_radius_m * p.odometry.counts_per_m
        self.steps = 0

    def q(self, joint):
        return float(self.data.qpos[self.model.joint(joint).qposadr[0]])

    def qd(self, joint):
        return float(self.data.qvel[self.model.joint(joint).dofadr[0]])

    def run(self, seconds: float) -> None:
        dt = self.model.opt.timestep
        steer_id, drive_id = self.model.actuator("steer_motor").id, self.model.actuator("drive_motor").id
        for _ in range(int(round(seconds / dt))):
            if self.steps % 2 == 0:
                self.steer_chip.sample(math.floor(self.q("steer_motor") * self.counts_per_rad_steer))
                self.drive_chip.sample(math.floor(self.q("odometry_wheel") * self.counts_per_rad_odometry))
            volts = self.stepper.phase_voltages(self.steer_chip.phases, self.steer_chip.pwm_duty)
            self.data.ctrl[steer_id] = self.stepper.torque(volts, self.q("steer_motor"), self.qd("steer_motor"), dt)
            self.data.ctrl[drive_id] = self.motor.torque(self.bridge, self.drive_chip.pwm_duty, self.qd("drive_motor"),
                                                         dt)
            mujoco.mj_step(self.model, self.data)
            self.steps += 1
        assert_no_warnings(self.data)


@pytest.fixture(scope="module")
def aligned():
    rig = ChipRig()
    rig.run(2 * ALIGN_SAMPLES * 2.048e-3 + 0.1)
    return rig


def test_steering_chip_aligns_its_stepper_then_holds_position(aligned):
    assert aligned.steer_chip.state == State.CONTROL
    start = aligned.steering.read_position()
    aligned.run(0.3)
    assert abs(aligned.steering.read_position() - start) <= 2


def test_steering_chip_turns_the_wheels_by_the_commanded_counts(aligned):
    rig = aligned
    before = rig.q("steer_1")
    yaw = chassis_yaw(rig.data, rig.model)
    rig.steering.move_to(rig.steer_chip.command + 360)  # 90 degrees of stepper = 12 degrees of wheel
    rig.run(1.0)
    assert abs(rig.steering.read_position() - rig.steer_chip.command) <= 2
    assert math.degrees(rig.q("steer_1") - before) == pytest.approx(12.0, abs=0.3)
    assert abs(math.degrees(chassis_yaw(rig.data, rig.model) - yaw)) < 0.1


def test_drive_chip_moves_the_robot_a_tenth_of_a_metre(aligned):
    rig = aligned
    xy = rig.data.qpos[:2].copy()
    rig.drive.move_to(rig.drive.read_position() + 1057)  # 0.1 m at 10575 counts/m
    rig.run(2.5)
    moved = float(np.linalg.norm(rig.data.qpos[:2] - xy))
    # it comes to rest inside the gearbox friction's dead band (case 2: about 3 mm)
    dead_band_m = friction_dead_band_m("2", rig.scene.params)
    assert moved == pytest.approx(0.1, abs=dead_band_m + 0.001)
    assert abs(rig.drive.read_position() - rig.drive_chip.command) <= dead_band_m * 10575 + 3
