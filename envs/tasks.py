"""The tasks: where an episode starts, what the controller is told, how it is scored (the
experimenter's side: the scoring reads ground truth, which no observation carries)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from model.arenas import get_arena

COLLISION_PENALTY = 1.0  # CHOSEN: a bump costs as much as reaching the goal gains
GOAL_RADIUS_M = 0.10  # CHOSEN: the goal is reached within 10 cm of its centre (the robot's odometry is good to ~1 cm here)
GOAL_MARGIN_M = 0.45  # CHOSEN: goals at least this far inside the walls (the robot's radius, 0.2 m, and room to stop)
GOAL_MIN_DISTANCE_M = 0.5  # CHOSEN: no goal closer to the start than this
CELL_M = 0.20  # CHOSEN: the exploring task's grid: the robot's radius


@dataclass
class Score:
    reward: float
    terminal: bool  # the episode has ended of itself (goal reached, a crash that ends it)


class Task(ABC):
    """An episode's set-up and scoring. Subclasses set ``name``, ``arena``, ``time_limit_s``."""

    name = "task"
    arena = "rectangle"
    time_limit_s = 60.0

    def begin(self, rng: np.random.Generator, truth_xy: tuple[float, float], start_yaw: float) -> None:
        """A new episode from the robot's true start."""

    def observation(self) -> dict[str, np.ndarray]:
        """What the task tells the controller (in the robot's odometric frame)."""
        return {}

    def observation_shapes(self) -> dict[str, tuple[int, ...]]:
        return {}

    @abstractmethod
    def score(self, truth_xy: tuple[float, float], new_bumps: int) -> Score:
        """This step's reward from the robot's true position and the bumpers newly pressed."""


class ReachGoal(Task):
    """Drive to a goal in the rectangle without touching anything. The goal is given in the
    odometric frame (where the robot's computer would be told it); reward: the true distance
    gained each step, +1 on arrival (within GOAL_RADIUS_M), -COLLISION_PENALTY on a bump, which
    ends the episode."""

    name = "reach_goal"
    time_limit_s = 60.0

    def begin(self, rng, truth_xy, start_yaw):
        half_x, half_y = (e / 2 - GOAL_MARGIN_M for e in get_arena(self.arena).extent_m)
        while True:
            goal = np.array([rng.uniform(-half_x, half_x), rng.uniform(-half_y, half_y)])
            if np.hypot(*(goal - truth_xy)) >= GOAL_MIN_DISTANCE_M:
                break
        self.goal = goal
        c, s = math.cos(-start_yaw), math.sin(-start_yaw)
        d = goal - np.asarray(truth_xy)
        self.goal_odometric = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
        self.distance = float(np.hypot(*d))

    def observation(self):
        return {"goal_m": self.goal_odometric.copy()}

    def observation_shapes(self):
        return {"goal_m": (2,)}

    def score(self, truth_xy, new_bumps):
        distance = float(np.hypot(*(self.goal - np.asarray(truth_xy))))
        reward, self.distance = self.distance - distance, distance
        if new_bumps:
            return Score(reward - COLLISION_PENALTY, True)
        if distance <= GOAL_RADIUS_M:
            return Score(reward + 1.0, True)
        return Score(reward, False)


class Explore(Task):
    """Cover the rectangle: reward 0.01 for each new CELL_M cell the robot's centre enters (the
    ground truth's grid, never observed), -0.1 for each bump (the episode goes on)."""

    name = "explore"
    time_limit_s = 120.0

    def begin(self, rng, truth_xy, start_yaw):
        self.visited = {self._cell(truth_xy)}

    @staticmethod
    def _cell(xy) -> tuple[int, int]:
        return int(math.floor(xy[0] / CELL_M)), int(math.floor(xy[1] / CELL_M))

    def score(self, truth_xy, new_bumps):
        cell = self._cell(truth_xy)
        reward = 0.0
        if cell not in self.visited:
            self.visited.add(cell)
            reward += 0.01
        return Score(reward - 0.1 * new_bumps, False)


TASKS = {task.name: task for task in (ReachGoal, Explore)}
