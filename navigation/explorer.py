"""Exploration and navigation with coverage (§5.4.1, Fig 5.4, spec algorithms.md).

Start exploring (avoid plus coverage, optionally wander); when the map's coverage is high enough
switch to navigation: lock on to the nearest node, choose the least-visited node as the
destination, plan with A*, and follow the route by the nodes' positions. Stuck (the estimated
position hardly moving for a while): while navigating, remove the link being travelled and
re-plan to the same goal, returning to exploration if the map has split; while exploring, turn
away to a random direction for a few rounds. The same code runs on the 2-D simulator and on the
twin: it sees only ranges with their confidence and the odometric estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navigation.astar import NoRoute, astar
from navigation.behaviours import DriveDemand, Gains, avoid, fuse, wander
from navigation.coverage import map_coverage
from navigation.topomap import TopoMap

STUCK_ROUNDS = 16  # CHOSEN: rounds of near-zero progress that mean "stuck"
STUCK_DISTANCE_DELTAS = 0.25  # CHOSEN: "near zero": every position of those rounds within a quarter of
# delta of their mean. A spread, not the net displacement, so that a dither between two nodes'
# coverage vectors (a limit cycle, seen in the maze) counts as stuck as well as a robot on a wall.
# Not the spec's "velocity stays zero": measured on the twin (§8.3's rectangle, delta 40 cm) it
# also fires on a robot driving straight at 5 cm/s (19 cm in the 16 rounds, a spread of 9.7 cm).
ESCAPE_ROUNDS = 4  # CHOSEN: rounds driven in a random direction to get away in exploration
ARRIVAL_DELTAS = 0.35  # CHOSEN: a route node is reached within this fraction of delta


@dataclass
class ExplorerLog:
    removed_links: list[tuple[int, int]] = field(default_factory=list)
    goals_reached: int = 0
    switches: list[tuple[float, str]] = field(default_factory=list)


class Explorer:
    def __init__(self, topomap: TopoMap, gains: Gains = Gains(wander=0.0, avoid=0.25, coverage=1.0),
                 coverage_to_navigate: float = 0.8, seed: int = 0, navigate: bool = True):
        self.map = topomap
        self.gains = gains
        self.coverage_to_navigate = coverage_to_navigate
        self.allow_navigation = navigate
        self.rng = np.random.default_rng(seed)
        self.mode = "explore"
        self.coverage = 0.0
        self.vectors: dict[int, tuple[float, float]] = {}
        self.route: list[int] = []
        self.goal: int | None = None
        self.direction = 0.0
        self.escape = 0
        self._recent: list[tuple[float, float]] = []
        self.log = ExplorerLog()
        self.time_s = 0.0
        self.final_goal: int | None = None  # navigate_to: stop there instead of choosing a new goal
        self.arrived = False

    # ------------------------------------------------------------------ sensing

    def step(self, time_s: float, x: float, y: float, ranges: list[float | None], valid: list[bool] | None = None,
             head_angle_rad: float = 0.0, power: float = 1.0, field_oe: list[float] | None = None,
             echoed: list[bool] | None = None) -> DriveDemand:
        """One round: update the map (with the magnetic field, in the odometric frame, where the
        robot reads one, and which ranges stand on an echo, where the sensing tells: all when
        None), choose the demand."""
        self.time_s = time_s
        full = [r for r in ranges]
        if all(r is not None for r in full):
            made = self.map.update(x, y, full, field_oe, echoed)
            if made is not None or not self.vectors:
                self.coverage, self.vectors = map_coverage(self.map)
        self._recent.append((x, y))
        del self._recent[:-STUCK_ROUNDS]
        stuck = len(self._recent) == STUCK_ROUNDS and _spread(self._recent) < STUCK_DISTANCE_DELTAS * self.map.delta_m
        if stuck:
            self._recent.clear()
            self._on_stuck()
        if self.mode == "explore" and self.allow_navigation and self.coverage >= self.coverage_to_navigate:
            self._switch("navigate")
        avoid_v = avoid(ranges, valid, head_angle_rad)
        if self.escape > 0:
            self.escape -= 1
            target_v = np.array([math.cos(self.direction), math.sin(self.direction)])
        elif self.mode == "navigate":
            if self.arrived:
                return DriveDemand(self.direction, 0.0)
            target_v = self._route_vector(x, y)
        else:
            target_v = np.array(self.vectors.get(self.map.current, (0.0, 0.0)))
        wander_v = wander(self.direction, self.rng) if self.gains.wander else np.zeros(2)
        demand = fuse(wander_v, avoid_v, target_v, self.gains, max_power=power)
        if demand.power > 0:
            self.direction = demand.direction_rad
        return DriveDemand(self.direction, demand.power)

    # --------------------------------------------------------------- navigation

    def navigate_to(self, goal: int) -> None:
        """Navigate to one node (A* through the map) and stop there."""
        if goal not in self.map.nodes:
            raise KeyError(f"no node {goal} in the map")
        self._switch("navigate")
        self.final_goal = self.goal = goal
        self.arrived = False

    def _switch(self, mode: str) -> None:
        self.mode = mode
        self.log.switches.append((self.time_s, mode))
        self.route, self.goal = [], None
        if mode == "explore":
            self.final_goal = None

    def _plan(self, start: int) -> bool:
        if self.final_goal is not None:
            self.goal = self.final_goal
        elif self.goal is None or self.goal == start:
            self.goal = self.map.least_visited(exclude=start)
        if self.goal is None:
            return False
        try:
            self.route = astar(self.map, start, self.goal)
            return True
        except NoRoute:
            return False

    def _route_vector(self, x: float, y: float) -> np.ndarray:
        here = self.map.nearest(x, y)
        if not self.route and not self._plan(here):
            self._switch("explore")
            return np.zeros(2)
        target = self.map.nodes[self.route[0]]
        if target.distance_to(x, y) < ARRIVAL_DELTAS * self.map.delta_m:
            self.route.pop(0)
            if not self.route:
                self.log.goals_reached += 1
                if self.final_goal is not None:
                    self.arrived = True
                    return np.zeros(2)
                self.goal = None
                if not self._plan(here):
                    self._switch("explore")
                    return np.zeros(2)
            target = self.map.nodes[self.route[0]]
        v = np.array([target.x_m - x, target.y_m - y])
        n = float(np.hypot(*v))
        return v / n if n > 1e-9 else np.zeros(2)

    def _on_stuck(self) -> None:
        if self.mode == "navigate" and self.route:
            here = self.map.current
            ahead = self.route[0]
            if here is not None and here != ahead and self.map.unlink(here, ahead):
                self.log.removed_links.append((here, ahead))
            self.route = []
            if here is not None and not self._plan(here):
                self._switch("explore")
        self.direction = float(self.rng.uniform(0, 2 * math.pi))
        self.escape = ESCAPE_ROUNDS


def _spread(points: list[tuple[float, float]]) -> float:
    """The largest distance of the points from their mean."""
    p = np.asarray(points)
    return float(np.max(np.hypot(*(p - p.mean(axis=0)).T)))
