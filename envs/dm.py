"""A dm_env environment of the robot (dm_control's conventions: ``dm_env.Environment``, array
specs for observations and actions).

Every ``step`` is one decision of the robot's computer: the action goes to the chips (the drive
chip's Integral Velocity, whole counts per sample, as the robot's behaviours drove; the
steering chip's position; the head's steps), a magnetometer
count is started, and the twin runs CONTROL_PERIOD_S at full fidelity (physics, chips, EERUF
sonar, encoders, bumpers). The observation is what the robot's computer then has, read through
its interface (twin/robot.py): the last sensing round's ranges with EERUF's verdicts, the
odometry, the wheels' and head's angles, the last magnetometer reading, the bumpers; and what
the task tells it (a goal in the odometric frame). Ground truth only scores (envs/tasks.py).
"""

from __future__ import annotations

import math

import dm_env
import numpy as np
from dm_env import specs

from envs.tasks import TASKS, Task
from navigation.onboard.behaviour import ACCELERATION_REG
from model.params import DEFAULT_PARAMS, RobotParams
from model.thesis import SONAR_COUNT, linearised_field_oe
from twin.runtime import Twin, TwinConfig
from twin.sensors.eeruf import EERUFParams

CONTROL_PERIOD_S = 0.25  # §7.3: the robot's sensing period in the mapping runs: one decision a round
MAX_SPEED_M_S = 0.3  # §7.2: the drive's top speed at 12 V
ROBOT_OBSERVATIONS = {"sonar_ranges_m": (SONAR_COUNT,), "sonar_valid": (SONAR_COUNT,), "odometry": (3,),
                      "wheel_angle_rad": (1,), "head_angle_rad": (1,), "magnetometer_oe": (2,),
                      "bumpers": (SONAR_COUNT,)}
# Each observation's bounds. CHOSEN where the physics sets none: odometry within 100 m and 100
# turns of its start, the field within 2 Oe (four times the Earth's), a goal within 100 m.
BOUNDS = {"sonar_ranges_m": (0.0, DEFAULT_PARAMS.head.sonar_reach_m), "sonar_valid": (0.0, 1.0),
          "odometry": ([-100.0, -100.0, -200 * math.pi], [100.0, 100.0, 200 * math.pi]),
          "wheel_angle_rad": (-2 * math.pi, 2 * math.pi), "head_angle_rad": (-math.pi, math.pi),
          "magnetometer_oe": (-2.0, 2.0), "bumpers": (0.0, 1.0), "goal_m": (-100.0, 100.0)}


class SynchroDriveEnv(dm_env.Environment):
    """The robot doing ``task`` (a name of envs/tasks.py TASKS, or a Task).

    Actions (float64, shape (3,)): the drive's speed (m/s, -0.3..0.3), the wheels' angle on the
    chassis (rad, -pi..pi), the head's angle on the chassis (rad, within its 315 degrees).
    """

    def __init__(self, task: str | Task = "reach_goal", seed: int = 0, params: RobotParams = DEFAULT_PARAMS,
                 control_period_s: float = CONTROL_PERIOD_S):
        if isinstance(task, str):
            if task not in TASKS:
                raise ValueError(f"unknown task {task!r}; known tasks: {', '.join(TASKS)}")
            task = TASKS[task]()
        self.task, self.params, self.control_period_s = task, params, control_period_s
        self._seed_sequence = np.random.SeedSequence(seed)
        self.seed = seed
        head_half = math.radians(params.head.range_deg) / 2
        self._action_spec = specs.BoundedArray((3,), np.float64, minimum=[-MAX_SPEED_M_S, -math.pi, -head_half],
                                               maximum=[MAX_SPEED_M_S, math.pi, head_half], name="action")
        shapes = {**ROBOT_OBSERVATIONS, **task.observation_shapes()}
        self._observation_spec = {
            name: specs.BoundedArray(shape, np.float64, *(np.broadcast_to(b, shape) for b in BOUNDS[name]), name=name)
            for name, shape in shapes.items()}
        self.twin: Twin | None = None
        self._reset_next = True

    # ---------------------------------------------------------------- dm_env

    def action_spec(self) -> specs.BoundedArray:
        return self._action_spec

    def observation_spec(self) -> dict[str, specs.Array]:
        return self._observation_spec

    def reset(self) -> dm_env.TimeStep:
        """A new episode: a fresh twin at the arena's start, seeded from the environment's seed
        and the episode's number (so the k-th episode of a seed is always the same)."""
        episode_seed, task_seed = self._seed_sequence.spawn(1)[0].generate_state(2)
        self.twin = Twin(TwinConfig(arena=self.task.arena, floor="tile", seed=int(episode_seed),
                                    eeruf=EERUFParams(period_s=self.control_period_s)), self.params)
        robot = self.twin.robot
        self._last_round = None
        robot.install(self._on_round)  # the robot's software keeps the last sensor vector
        self._field = (0.0, 0.0)
        self._head_target = robot.head_steps
        self.twin.hardware.sensing.start(None)
        self.twin.run_for(self.control_period_s)  # a first sensing round before the first decision
        self.task.begin(np.random.default_rng(int(task_seed)), tuple(float(v) for v in self.twin.experimenter.truth.xy),
                        float(self.twin.experimenter.truth.yaw))
        self._reset_next = False
        return dm_env.restart(self._observation())

    def step(self, action) -> dm_env.TimeStep:
        if self._reset_next:
            return self.reset()
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (3,) or not np.all(np.isfinite(action)):
            raise ValueError(f"an action is three finite numbers (speed m/s, wheel angle rad, head angle rad), got {action!r}")
        speed, wheel, head = np.clip(action, self._action_spec.minimum, self._action_spec.maximum)
        robot = self.twin.robot
        if robot.collision_bits:  # the robot's software resets the register and drives on
            robot.clear_collision()
        c = robot.constants
        robot.steering.move_to(round(math.degrees(wheel) * c.counts_per_wheel_degree))
        robot.drive.set_integral_velocity(c.velocity_register(speed), acceleration_reg=ACCELERATION_REG)
        target = round(head / c.head_step_rad)
        steps = target - self._head_target  # relative to the steps already queued, not to those made
        if steps:
            robot.step_head(steps)
            self._head_target = target
        robot.read_magnetometer(self._on_counts)
        bumps_before = bin(robot.collision_bits).count("1")
        self.twin.run_for(self.control_period_s)
        new_bumps = max(0, bin(robot.collision_bits).count("1") - bumps_before)
        score = self.task.score(tuple(float(v) for v in self.twin.experimenter.truth.xy), new_bumps)
        observation = self._observation()
        if score.terminal:
            self._reset_next = True
            return dm_env.termination(score.reward, observation)
        if self.twin.time_s >= self.task.time_limit_s:
            self._reset_next = True
            return dm_env.truncation(score.reward, observation)
        return dm_env.transition(score.reward, observation)

    # ---------------------------------------------------------------- the robot's side

    def _on_round(self, sensor_vector) -> None:
        self._last_round = sensor_vector

    def _on_counts(self, count_a: int, count_b: int) -> None:
        self._field = (linearised_field_oe(count_a, "A"), linearised_field_oe(count_b, "B"))

    def _observation(self) -> dict[str, np.ndarray]:
        robot = self.twin.robot
        reach = robot.constants.sonar_reach_m
        sv = self._last_round
        if sv is None:
            ranges, valid = np.full(SONAR_COUNT, reach), np.zeros(SONAR_COUNT)
        else:
            ranges = np.array([reach if r is None else r for r in sv.ranges_m], dtype=np.float64)
            valid = np.array(sv.valid, dtype=np.float64)
        o = robot.odometry
        bits = robot.collision_bits
        out = {"sonar_ranges_m": ranges, "sonar_valid": valid, "odometry": np.array([o.x_m, o.y_m, o.theta_rad]),
               "wheel_angle_rad": np.array([robot.wheel_angle()]), "head_angle_rad": np.array([robot.head_angle()]),
               "magnetometer_oe": np.array(self._field, dtype=np.float64),
               "bumpers": np.array([(bits >> k) & 1 for k in range(SONAR_COUNT)], dtype=np.float64)}
        out.update({k: np.asarray(v, dtype=np.float64) for k, v in self.task.observation().items()})
        return out
