"""The dm_env environment as a Gymnasium environment (``gymnasium.Env``), registered as
``SynchroDrive/ReachGoal-v0`` and ``SynchroDrive/Explore-v0``:

>>> import gymnasium, envs.gym  # noqa: F401  (registers the ids)
>>> env = gymnasium.make("SynchroDrive/ReachGoal-v0", render_mode="rgb_array")
>>> observation, info = env.reset(seed=0)

``reset(seed=...)`` reseeds the episodes; ``render()`` (``render_mode="rgb_array"``) renders the
arena off-screen (MUJOCO_GL=egl). Observations are float32 boxes (a dict of them), the action a
float32 box; the same as envs/dm.py otherwise.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from envs.dm import SynchroDriveEnv
from twin.render import render_frame

RENDER_SIZE = (480, 360)  # CHOSEN: width, height of an rgb_array frame
IDS = {"SynchroDrive/ReachGoal-v0": "reach_goal", "SynchroDrive/Explore-v0": "explore"}


class SynchroDriveGym(gymnasium.Env):
    """``task`` as in envs/tasks.py; ``render_mode`` None or "rgb_array"."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, task: str = "reach_goal", render_mode: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode is None or 'rgb_array', got {render_mode!r}")
        self.task_name, self.render_mode = task, render_mode
        self._env = SynchroDriveEnv(task, seed=0)
        a = self._env.action_spec()
        self.action_space = spaces.Box(a.minimum.astype(np.float32), a.maximum.astype(np.float32), dtype=np.float32)
        self.observation_space = spaces.Dict({
            name: spaces.Box(spec.minimum.astype(np.float32), spec.maximum.astype(np.float32), dtype=np.float32)
            for name, spec in self._env.observation_spec().items()})

    @staticmethod
    def _cast(observation: dict) -> dict:
        return {k: np.asarray(v, dtype=np.float32) for k, v in observation.items()}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._env = SynchroDriveEnv(self.task_name, seed=seed)
        step = self._env.reset()
        return self._cast(step.observation), {"time_s": self._env.twin.time_s}

    def step(self, action):
        step = self._env.step(np.asarray(action, dtype=np.float64))
        terminated = step.last() and step.discount == 0.0
        truncated = step.last() and not terminated
        return self._cast(step.observation), float(step.reward), terminated, truncated, {"time_s": self._env.twin.time_s}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        twin = self._env.twin
        width, height = RENDER_SIZE
        return render_frame(twin.scene, twin.data, width=width, height=height, view="arena")

    @property
    def twin(self):
        """The twin of the present episode (for recording and for ground truth, not for a policy)."""
        return self._env.twin


for _id, _task in IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point="envs.gym:SynchroDriveGym", kwargs={"task": _task},
                           max_episode_steps=None)
