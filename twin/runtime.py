"""The twin: physics, the two chips, the motors, the sensors and the host on one clock.

Every physics step (1.024 ms) the motor models turn the chips' outputs into torques on the
model's motor shafts; the chips sample every second step (2.048 ms); the sonar fires at its
EERUF times; the magnetometer counts over its 40 ms window; the host's odometry interrupt and
behaviour loop run when they are due. Ground truth (:attr:`Twin.truth`) is kept apart from the
host's information. A MuJoCo warning or a non-finite state stops the run with
:class:`TwinNumericalError` naming the time and the cause.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np

from controllers.head_stepper import HeadStepperDriver
from controllers.hctl1100 import HCTL1100
from controllers.host_api import MotionController
from controllers.motors import DCMotor, HBridge
from controllers.stepper import StepperMotor
from model.arenas import get_arena
from model.params import DEFAULT_PARAMS, RobotParams
from model.scene import Scene, chassis_yaw, load_scene
from twin.host import Host
from twin.scheduler import Scheduler
from twin.sensors.bumpers import Bumpers
from twin.sensors.eeruf import EERUF, EERUFParams
from twin.sensors.encoders import Encoders
from twin.sensors.magnetometer import Magnetometer, MagnetometerParams
from twin.sensors.sonar import SonarArray, SonarParams

CHIP_SAMPLE_STEPS = 2  # 2.048 ms = two physics steps of 1.024 ms (§7.2)


class TwinNumericalError(RuntimeError):
    """The physics went wrong: the message names the simulated time and the cause."""


@dataclass(frozen=True)
class TwinConfig:
    arena: str = "open"
    floor: str = "tile"
    start_pose: tuple[float, float, float] | None = None  # x, y, yaw in the arena (default: the arena's)
    seed: int = 0
    drive_case: str = "2"  # §7.2: case 2 for Position Control
    align_steering: bool = False  # run the chip's 8.4 s Align (True) or start aligned at home
    eeruf: EERUFParams = field(default_factory=EERUFParams)
    sonar: SonarParams = field(default_factory=SonarParams)
    magnetometer: MagnetometerParams = field(default_factory=MagnetometerParams)


class GroundTruth:
    """What really happened, for scoring and logging only; the host never reads it."""

    def __init__(self, twin: "Twin"):
        self._twin = twin
        m = twin.model
        self._root = int(m.joint("root").qposadr[0])
        self._head = int(m.joint("head").qposadr[0])

    @property
    def xy(self) -> np.ndarray:
        return self._twin.data.qpos[self._root:self._root + 2].copy()

    @property
    def yaw(self) -> float:
        return chassis_yaw(self._twin.data, self._twin.model)

    @property
    def head_world_angle(self) -> float:
        return self.yaw + float(self._twin.data.qpos[self._head])

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self._twin.data.qvel[0:2]))


class Twin:
    def __init__(self, config: TwinConfig = TwinConfig(), params: RobotParams = DEFAULT_PARAMS,
                 scene: Scene | None = None):
        self.config = config
        self.params = params
        if scene is None:
            arena = get_arena(config.arena)
            if config.start_pose is not None:
                arena = dataclasses.replace(arena, start_pose=tuple(config.start_pose))
            scene = load_scene(arena, config.floor, params)
        self.scene = scene
        self.model = self.scene.model
        self.data = self.scene.make_data()
        self.scheduler = Scheduler(self.model.opt.timestep)
        seeds = np.random.SeedSequence(config.seed).generate_state(4)

        self.drive_chip, self.steer_chip = HCTL1100("drive"), HCTL1100("steering")
        self.drive, self.steering = MotionController(self.drive_chip), MotionController(self.steer_chip)
        self.drive.initialise(config.drive_case)
        self.steering.initialise_stepper(align=config.align_steering)
        self.dc_motor = DCMotor.from_params(params)
        self.bridge = HBridge.from_params(params)
        self.steer_stepper, self.head_stepper = StepperMotor(params.stepper), StepperMotor(params.stepper)
        self.head_driver = HeadStepperDriver()
        self.head_driver.energise()

        self.encoders = Encoders(self.model, params)
        self.bumpers = Bumpers(self.model)
        arena = self.scene.arena
        north = math.radians(arena.magnetic_north_deg)
        self.magnetometer = Magnetometer((arena.field_oe * math.cos(north), arena.field_oe * math.sin(north)),
                                         config.magnetometer, seed=int(seeds[0]))
        self.sonar = SonarArray(self.model, config.sonar, seed=int(seeds[1]))
        self.host = Host(params, self.drive, self.steering, self.head_driver, self.bumpers)
        self.eeruf = EERUF(self.scheduler, self.sonar, lambda: self.data, config.eeruf, self.host.velocity,
                           self.host.sensor_axis_angle, self._on_round, self._on_reading,
                           lambda: (self.host.odometry.x_m, self.host.odometry.y_m))
        self.truth = GroundTruth(self)
        self.listeners: list[Callable[["Twin"], None]] = []  # called after every physics step (logging)
        self.round_listeners: list[Callable] = []
        self.reading_listeners: list[Callable] = []
        self.magnetometer_listeners: list[Callable[[int, int], None]] = []

        m = self.model
        self._a_drive, self._a_steer, self._a_head = (m.actuator(n).id for n in ("drive_motor", "steer_motor", "head_motor"))
        self._q_drive, self._q_steer, self._q_head = (int(m.joint(n).qposadr[0]) for n in ("drive_motor", "steer_motor",
                                                                                              "head_motor"))
        self._v_drive, self._v_steer, self._v_head = (int(m.joint(n).dofadr[0]) for n in ("drive_motor", "steer_motor",
                                                                                             "head_motor"))
        self._warnings = self.data.warning
        self.scheduler.every(CHIP_SAMPLE_STEPS * self.model.opt.timestep, self._sample_chips, "chips")

    # ------------------------------------------------------------------ clock

    @property
    def time_s(self) -> float:
        return self.scheduler.time_s

    def _sample_chips(self, t: float) -> None:
        self.steer_chip.sample(self.encoders.steering_counts(self.data))
        self.drive_chip.sample(self.encoders.odometry_counts(self.data))
        self.host.on_chip_sample(t)
        new = self.bumpers.poll(self.data)
        if new:
            self.host.handle_new_bumps(new)

    def _motor_torques(self) -> None:
        d, dt = self.data, self.model.opt.timestep
        qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl
        steer_q, head_q = self._q_steer, self._q_head
        drive_v, steer_v, head_v = self._v_drive, self._v_steer, self._v_head
        duty = self.drive_chip.pwm_duty
        ctrl[self._a_drive] = self.dc_motor.torque(self.bridge, duty, float(qvel[drive_v]), dt)
        chip = self.steer_chip
        ctrl[self._a_steer] = self.steer_stepper.torque_from_phases(chip.phases, chip.pwm_duty, float(qpos[steer_q]),
                                                                    float(qvel[steer_v]), dt)
        ctrl[self._a_head] = self.head_stepper.torque_from_phases(self.head_driver.phases, 1.0, float(qpos[head_q]),
                                                                  float(qvel[head_v]), dt)

    def step(self) -> None:
        scheduler = self.scheduler
        if scheduler.has_due():
            scheduler.run_due()
        self._motor_torques()
        mujoco.mj_step(self.model, self.data)
        scheduler.steps += 1
        if self._warnings.number.any():
            self._check()
        for listener in self.listeners:
            listener(self)

    def _check(self) -> None:
        counts = self._warnings.number
        if counts.any():
            i = int(np.nonzero(counts)[0][0])
            raise TwinNumericalError(f"MuJoCo warning {mujoco.mjtWarning(i).name} at t = {self.time_s:.4f} s "
                                     f"(index {self._warnings[i].lastinfo})")
        # MuJoCo's own checks (mj_checkPos/Vel/Acc) raise BADQPOS/BADQVEL/BADQACC warnings on a
        # non-finite or huge state, so the warning counters cover it.

    def run_for(self, seconds: float, progress: Callable[[float], None] | None = None) -> None:
        steps = int(round(seconds / self.model.opt.timestep))
        report = max(1, steps // 100)
        for i in range(steps):
            self.step()
            if progress is not None and i % report == 0:
                progress(self.time_s)

    def run_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        """Step until ``done()`` or ``timeout_s`` of simulated time; return whether done."""
        end = self.time_s + timeout_s
        while self.time_s < end:
            if done():
                return True
            self.step()
        return done()

    # ------------------------------------------------------------ the experimenter

    def displace_robot(self, dx_m: float = 0.0, dy_m: float = 0.0, dyaw_rad: float = 0.0) -> None:
        """The experimenter lifts the robot, moves it by (dx, dy) and turns it by dyaw about its
        own vertical axis, and puts it down at rest (§8.2's disturbances): every joint inside
        the robot keeps its angle, so no encoder sees it."""
        root = self.truth._root
        dof = int(self.model.joint("root").dofadr[0])
        q = self.data.qpos
        q[root] += dx_m
        q[root + 1] += dy_m
        turned = np.zeros(4)
        mujoco.mju_mulQuat(turned, np.array([math.cos(dyaw_rad / 2), 0.0, 0.0, math.sin(dyaw_rad / 2)]),
                           q[root + 3:root + 7].copy())
        q[root + 3:root + 7] = turned
        self.data.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ head

    def step_head(self, steps: int, rate_steps_per_s: float = 100.0) -> None:
        """Queue ``steps`` full head steps (signed) at a rate, as the host's stepping routine."""
        direction = 1 if steps > 0 else -1
        for k in range(abs(steps)):
            self.scheduler.after((k + 1) / rate_steps_per_s, lambda t: self.head_driver.step(direction), "head.step")

    # ------------------------------------------------------------- magnetometer

    def read_magnetometer(self, on_counts: Callable[[int, int], None]) -> None:
        """Start the 0.04 s counting window; ``on_counts(A, B)`` when it ends (§6.4.7)."""
        window = self.config.magnetometer.window_s
        start_field = self._field_at_sensors()

        def finish(t: float) -> None:
            field_mid = 0.5 * (start_field + self._field_at_sensors())
            counts = self.magnetometer.counts(field_mid)
            for listener in self.magnetometer_listeners:
                listener(*counts)
            on_counts(*counts)

        self.scheduler.after(window, finish, "magnetometer.window")

    def _field_at_sensors(self) -> np.ndarray:
        x, y = self.truth.xy
        return self.magnetometer.field_in_head(x, y, self.truth.head_world_angle, self.head_driver.step_index)

    # ------------------------------------------------------------------ sonar

    def _on_round(self, sensing_round) -> None:
        self.host.on_round(sensing_round)
        for listener in self.round_listeners:
            listener(sensing_round)

    def _on_reading(self, reading, accepted) -> None:
        for listener in self.reading_listeners:
            listener(reading, accepted)
