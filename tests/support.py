"""Helpers for the model tests: simple joint servos standing in for the chips (issue 3), and
stepping with MuJoCo's warnings checked."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from controllers.motors import DCMotor

from model.params import DEFAULT_PARAMS, RobotParams
from model.scene import Scene, chassis_yaw, load_scene, standalone_params

STEERING_KP_NM_PER_RAD = 1.0  # at the stepper shaft; explicit-stable at 1.024 ms on its rotor
STEERING_KD_NM_S_PER_RAD = 0.003
DRIVE_HOLD_KP_NM_PER_RAD = 50.0
DRIVE_HOLD_KD_NM_S_PER_RAD = 2.0


def bare_scene(arena="open", floor="tile", params: RobotParams = DEFAULT_PARAMS) -> Scene:
    """The scene as bare MuJoCo steps it, without the twin's compiled loop: the tyres' spin
    resistance on the steering shafts (model.scene.standalone_params)."""
    return load_scene(arena, floor, standalone_params(params))


class Rig:
    """A scene's model and data with named access to joints and motors."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.model = scene.model
        self.data = scene.make_data()
        self.dt = self.model.opt.timestep

    def q(self, joint: str) -> float:
        return float(self.data.qpos[self.model.joint(joint).qposadr[0]])

    def qd(self, joint: str) -> float:
        return float(self.data.qvel[self.model.joint(joint).dofadr[0]])

    def set_torque(self, motor: str, torque: float) -> None:
        i = self.model.actuator(motor).id
        low, high = self.model.actuator_ctrlrange[i]
        self.data.ctrl[i] = float(np.clip(torque, low, high))

    def servo(self, motor: str, target: float, rate: float, kp: float, kd: float) -> None:
        self.set_torque(motor, kp * (target - self.q(motor)) + kd * (rate - self.qd(motor)))

    def hold_drive(self) -> None:
        self.servo("drive_motor", 0.0, 0.0, DRIVE_HOLD_KP_NM_PER_RAD, DRIVE_HOLD_KD_NM_S_PER_RAD)

    def steer_wheels_to(self, wheel_angle: float, rate: float = 0.0) -> None:
        gear = self.scene.params.steering.gear_ratio
        self.servo("steer_motor", wheel_angle * gear, rate * gear, STEERING_KP_NM_PER_RAD, STEERING_KD_NM_S_PER_RAD)

    def step(self, n: int = 1) -> None:
        """Physics steps with the torques set, the gearbox's Stribeck relief added to the drive
        motor's by the DC motor's own compiled law, as the twin's inner loop adds it
        (controllers/motors.py, DCMotor.friction_relief)."""
        drive = self.model.actuator("drive_motor").id
        speed_address = self.model.joint("drive_motor").dofadr[0]
        motor = DCMotor.from_params(self.scene.params)
        for _ in range(n):
            torque = self.data.ctrl[drive]
            self.data.ctrl[drive] = torque + motor.friction_relief(float(self.data.qvel[speed_address]))
            mujoco.mj_step(self.model, self.data)
            self.data.ctrl[drive] = torque
        assert_no_warnings(self.data)

    def xy(self) -> np.ndarray:
        return self.data.qpos[self.model.joint("root").qposadr[0]:][:2].copy()

    def yaw(self) -> float:
        return chassis_yaw(self.data, self.model)

    def odometry_distance_m(self) -> float:
        return self.q("odometry_wheel") * self.scene.params.odometry.rolling_radius_m

    def settle(self, seconds: float = 0.3) -> None:
        for _ in range(int(seconds / self.dt)):
            self.hold_drive()
            self.steer_wheels_to(self.q("steer_motor") / self.scene.params.steering.gear_ratio)
            self.step()


def assert_no_warnings(data: mujoco.MjData) -> None:
    counts = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))
              if data.warning[i].number}
    assert not counts, f"MuJoCo warnings at t={data.time:.4f} s: {counts}"
    assert np.all(np.isfinite(data.qpos)), f"non-finite state at t={data.time:.4f} s"


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi
