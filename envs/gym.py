"""The dm_env environment as a Gymnasium environment (``gymnasium.Env``).

Registered ids (each with a normalised-action id beside it, for learning libraries that expect
actions in [-1, 1]):

=======================================  ==========  ============  =================
id                                       task        actions       max_episode_steps
=======================================  ==========  ============  =================
``SynchroDrive/ReachGoal-v0``            reach_goal  SI units      240 (60 s)
``SynchroDrive/ReachGoalNormalized-v0``  reach_goal  [-1, 1] each  240 (60 s)
``SynchroDrive/Explore-v0``              explore     SI units      480 (120 s)
``SynchroDrive/ExploreNormalized-v0``    explore     [-1, 1] each  480 (120 s)
=======================================  ==========  ============  =================

>>> import gymnasium, envs.gym  # noqa: F401  (registers the ids)
>>> env = gymnasium.make("SynchroDrive/ReachGoal-v0", render_mode="rgb_array")
>>> observation, info = env.reset(seed=0)

## Action space

``Box(3,)``, float32. One step is one decision of the robot's computer, every 0.25 s (§7.3's
sensing period); the twin runs at full fidelity between decisions (envs/dm.py).

===  ===================================  ======  =====  ====  ================================
idx  action                               min     max    unit  normalised (the ``*Normalized`` ids)
===  ===================================  ======  =====  ====  ================================
0    drive speed along the wheels         -0.3    0.3    m/s   -1..1 -> -0.3..0.3
1    wheels' angle on the chassis         -pi     pi     rad   -1..1 -> -pi..pi
2    head's angle on the chassis          -2.749  2.749  rad   -1..1 -> half the head's 315 deg
===  ===================================  ======  =====  ====  ================================

Speeds are rounded to the drive chip's whole counts per sample, as the robot's behaviours drove.

## Observation space

``Dict`` of float32 ``Box`` es: what the robot's computer had, read through its interface
(ground truth only scores).

====================  =====  ===============================================  ==============  =====
key                   shape  meaning                                          bounds          unit
====================  =====  ===============================================  ==============  =====
``sonar_ranges_m``    (8,)   the last sonar round's ranges (the reach where   0..10.5         m
                             no echo came)
``sonar_valid``       (8,)   1 where EERUF accepted the reading               0..1            --
``odometry``          (3,)   the host's odometric x, y, heading               +-100, +-200 pi m, rad
``wheel_angle_rad``   (1,)   the wheels' angle from the steering encoder      +-2 pi          rad
``head_angle_rad``    (1,)   the head's angle from its stepper's steps        +-pi            rad
``magnetometer_oe``   (2,)   the last magnetometer reading, sensors A and B   +-2             Oe
``bumpers``           (8,)   the collision register's bits                    0..1            --
``goal_m``            (2,)   reach_goal only: the goal in the odometric frame +-100           m
====================  =====  ===============================================  ==============  =====

## Rewards, start and end

As the task defines them (envs/tasks.py): reach_goal rewards the true distance gained, +1 on
arrival within 10 cm, -1 for a bump, which ends the episode (``terminated``); explore rewards
0.01 for each new 20 cm cell and -0.1 a bump. Each episode starts at the arena's start pose, the
goal drawn from the seed. ``truncated`` at the task's time limit (and by ``max_episode_steps``).
``step`` after the episode ended, without ``reset``, is an error (``gymnasium.error.ResetNeeded``).

``reset(seed=...)`` reseeds the episodes; ``render()`` (``render_mode="rgb_array"``) renders the
arena off-screen (the GL backend is chosen by the model layer, ``model/gl.py``).

## Version history

- v0: the first version (SI actions; ``*Normalized-v0``: the same with actions in [-1, 1]).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces

from envs.dm import CONTROL_PERIOD_S, SynchroDriveEnv
from envs.tasks import TASKS

RENDER_SIZE = (480, 360)  # CHOSEN: width, height of an rgb_array frame
IDS = {"SynchroDrive/ReachGoal-v0": "reach_goal", "SynchroDrive/Explore-v0": "explore"}
NORMALIZED_IDS = {"SynchroDrive/ReachGoalNormalized-v0": "reach_goal",
                  "SynchroDrive/ExploreNormalized-v0": "explore"}


def max_episode_steps(task: str) -> int:
    """The decisions in one of ``task``'s episodes: its time limit over the control period."""
    return math.ceil(TASKS[task].time_limit_s / CONTROL_PERIOD_S)


class SynchroDriveGym(gymnasium.Env):
    """The robot doing ``task`` (envs/tasks.py); ``render_mode`` None or "rgb_array";
    ``normalized_actions`` scales each action from [-1, 1] onto its SI range (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1 / CONTROL_PERIOD_S)}

    def __init__(self, task: str = "reach_goal", render_mode: str | None = None, normalized_actions: bool = False):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode is None or 'rgb_array', got {render_mode!r}")
        self.task_name, self.render_mode, self.normalized_actions = task, render_mode, normalized_actions
        self._env = SynchroDriveEnv(task, seed=0)
        a = self._env.action_spec()
        self._si_low, self._si_high = a.minimum.astype(np.float64), a.maximum.astype(np.float64)
        if normalized_actions:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(a.minimum.astype(np.float32), a.maximum.astype(np.float32),
                                           dtype=np.float32)
        self.observation_space = spaces.Dict({
            name: spaces.Box(spec.minimum.astype(np.float32), spec.maximum.astype(np.float32), dtype=np.float32)
            for name, spec in self._env.observation_spec().items()})
        self._ended = True

    @staticmethod
    def _cast(observation: dict) -> dict:
        return {k: np.asarray(v, dtype=np.float32) for k, v in observation.items()}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._env = SynchroDriveEnv(self.task_name, seed=seed)
        step = self._env.reset()
        self._ended = False
        return self._cast(step.observation), {"time_s": self._env.twin.time_s}

    def si_action(self, action) -> np.ndarray:
        """The action in SI units (speed m/s, wheel angle rad, head angle rad)."""
        action = np.asarray(action, dtype=np.float64)
        if self.normalized_actions:
            return self._si_low + (np.clip(action, -1.0, 1.0) + 1.0) / 2.0 * (self._si_high - self._si_low)
        return action

    def step(self, action):
        if self._ended:
            raise gymnasium.error.ResetNeeded("the episode has ended (or not begun): call reset() before step()")
        step = self._env.step(self.si_action(action))
        terminated = step.last() and step.discount == 0.0
        truncated = step.last() and not terminated
        self._ended = step.last()
        return self._cast(step.observation), float(step.reward), terminated, truncated, {"time_s": self._env.twin.time_s}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        twin = self._env.twin
        width, height = RENDER_SIZE
        return twin.experimenter.render(width=width, height=height, view="arena")

    @property
    def twin(self):
        """The twin of the present episode (for recording and for ground truth, not for a policy)."""
        return self._env.twin


for _ids, _normalized in ((IDS, False), (NORMALIZED_IDS, True)):
    for _id, _task in _ids.items():
        if _id not in gymnasium.registry:
            gymnasium.register(id=_id, entry_point="envs.gym:SynchroDriveGym",
                               kwargs={"task": _task, "normalized_actions": _normalized},
                               max_episode_steps=max_episode_steps(_task))
