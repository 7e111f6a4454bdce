"""Visiting a map's nodes with odometric correction (§8.2-8.4, spec algorithms.md): the robot's side.

`NodeVisitor` drives from node to node through the map (A*), and on each arrival stands still,
fires the sensors, reads the magnetometer, corrects the pose estimate by K_xy and K_theta of the
error the node's data show and turns the head to cancel the chassis's estimated angle (so the
sensors point where they did when the map was made). Whoever runs it is told of each visit
(``on_visit``); the experimenter's scoring against the ground truth is in experiments/visits.py.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from typing import Callable

from navigation.astar import NoRoute, astar
from navigation.behaviours import DriveDemand
from navigation.correction import Pose, correct
from navigation.onboard.behaviour import BACK_OFF_ROUNDS, MAX_SPEED_M_S, ChipBehaviour, away_from_bumper
from navigation.topomap import TopoMap

SETTLE_ROUNDS = 4  # CHOSEN: rounds (1 s) at rest on arrival before the readings are used, as the mesh search
ARRIVAL_DELTAS = 0.12  # CHOSEN: a node on the route is reached within this fraction of the map's spacing
SLOW_DELTAS = 0.5  # CHOSEN: the speed falls off within this fraction of the spacing of the next node...
MIN_POWER_FRACTION = 0.3  # ...to no less than this fraction of the maximum
LEG_COLLISIONS_TO_UNLINK = 3  # CHOSEN: bumps on one leg that mean its link crosses an object (§5.5.3):
# the link is removed and the route planned again


@dataclass
class Visit:
    """One arrival at a node: the error the node's data showed (S_e), the correction made
    (K S_e), the estimate after it, whether a bumper was hit on the way, the head's step count
    while the sensors and the magnetometer were read (before it turned to cancel the new
    estimate), and whether the angle was sensed at all (the node held a recorded field and the
    magnetometer had been read; else e_theta is 0 for want of a reading)."""

    visit: int
    node: int
    time_s: float
    k_xy: float
    k_theta: float
    error_x_m: float
    error_y_m: float
    error_theta_deg: float
    correction_x_m: float
    correction_y_m: float
    correction_theta_deg: float
    estimated_x_m: float
    estimated_y_m: float
    estimated_theta_deg: float
    collided: bool
    head_steps: int
    heading_sensed: bool

    @property
    def estimated_error_m(self) -> float:
        return math.hypot(self.error_x_m, self.error_y_m)


GoalChooser = Callable[[TopoMap, int, int], int]  # (map, visits made, node nearest) -> next goal


def in_turn(order: list[int]) -> GoalChooser:
    """The nodes in the given order, round and round (§8.2, §8.3's saved map, §8.4)."""
    return lambda topomap, made, here: order[made % len(order)]


def least_visited(topomap: TopoMap, made: int, here: int) -> int:
    """The least visited node other than the one the robot is on (§8.3's navigation mode)."""
    goal = topomap.least_visited(exclude=here)
    return here if goal is None else goal


class NodeVisitor(ChipBehaviour):
    """Visit ``visits`` nodes chosen by ``next_goal``, correcting at each with ``gains(visit)``
    = (K_xy, K_theta); ``on_visit`` is told of each visit as it is made. A node in ``survey`` takes
    the readings made on the first arrival there as its own (a map made by hand, §8.2)."""

    def __init__(self, robot, topomap: TopoMap, next_goal: GoalChooser, visits: int,
                 gains: Callable[[int], tuple[float, float]], on_visit: Callable[[Visit], None] | None = None,
                 max_speed_m_s: float = MAX_SPEED_M_S, survey: set[int] = frozenset()):
        super().__init__(robot, max_speed_m_s)
        if not topomap.nodes:
            raise ValueError("the map is empty: there is nothing to visit")
        self.map = topomap
        self.next_goal = next_goal
        self.total = visits
        self.gains = gains
        self.on_visit = on_visit
        self.unsurveyed = set(survey)  # nodes whose readings are taken on the first arrival, not compared
        self.visits: list[Visit] = []
        self.route: list[int] = []
        self.goal: int | None = None
        self.phase = "travel"  # travel | settle | head
        self.readings: list[list[float]] = []
        self.settled = 0
        self.head_target = 0
        self.collided_since = False
        self.leg_of_block_before = False  # the leg under way when a block began (begin_block)
        self.back_off = 0
        self.back_off_direction = 0.0
        self.leg_collisions = 0
        self.last_node: int | None = None  # the route node reached last: the leg runs from it
        self.removed_links: list[tuple[int, int]] = []
        self.tolerance = ARRIVAL_DELTAS * topomap.delta_m
        self.head_step_rad = robot.constants.head_step_rad
        self.head_limit = int(robot.constants.head_range_rad / 2 / self.head_step_rad)

    @property
    def done(self) -> bool:
        return len(self.visits) >= self.total

    def begin_block(self) -> None:
        """Start a new block of visits (§8.3's switch from navigation without correction to
        navigation with it). The leg under way was planned and driven in the block before, whose
        collision ended it: the next visit's record carries none of that leg's contacts (the
        bumper's, pressed, released and pressed again as the robot backs off), the leg after
        carries its own."""
        self.collided_since = False
        self.leg_of_block_before = True

    def demand(self, sv, ranges, collided):
        self.collided_since |= collided and not self.leg_of_block_before
        stop = DriveDemand(0.0, 0.0)
        if self.done:
            return stop
        if self.phase == "settle":
            self._settle(sv)
            return stop
        if self.phase == "head":
            if self.robot.head_steps == self.head_target:
                self.phase = "travel"
            return stop
        x, y = sv.x_m, sv.y_m
        here = self.map.nearest(x, y)
        if collided:
            self._on_collision(sv, here)
        if self.back_off > 0:
            self.back_off -= 1
            return DriveDemand(self.back_off_direction, MIN_POWER_FRACTION)
        if self.goal is None:
            self.goal = self.next_goal(self.map, len(self.visits), here)
            self._plan(here)
        while self.route and self.map.nodes[self.route[0]].distance_to(x, y) < self.tolerance:
            self.last_node, self.leg_collisions = self.route.pop(0), 0
            if self.last_node == self.goal and not self.route:
                self.phase, self.settled, self.readings = "settle", 0, []
                return stop
        if not self.route:
            self.route = [self.goal]
        node = self.map.nodes[self.route[0]]
        d = math.hypot(node.x_m - x, node.y_m - y)
        power = max(MIN_POWER_FRACTION, min(1.0, d / (SLOW_DELTAS * self.map.delta_m)))
        return DriveDemand(math.atan2(node.y_m - y, node.x_m - x), power)

    def _plan(self, here: int) -> None:
        try:
            self.route = astar(self.map, here, self.goal)
        except NoRoute:
            self.route = [self.goal]  # the links came apart: straight for it

    def _on_collision(self, sv, here: int) -> None:
        """Back away from the bumper hit; after repeated bumps on one leg, remove its link (it
        crosses an object) and plan again."""
        self.back_off_direction = away_from_bumper(sv)
        self.back_off = BACK_OFF_ROUNDS
        self.leg_collisions += 1
        if self.leg_collisions >= LEG_COLLISIONS_TO_UNLINK and self.route and self.last_node is not None:
            if self.map.unlink(self.last_node, self.route[0]):
                self.removed_links.append((self.last_node, self.route[0]))
            self.leg_collisions = 0
            self._plan(here)

    def _settle(self, sv) -> None:
        self.settled += 1
        if self.settled <= 1:
            return  # the round the robot stopped in was fired on the move
        self.readings.append([r if ok else None for r, ok in zip(sv.ranges_m, sv.valid)])
        if self.settled <= SETTLE_ROUNDS or self.field.latest is None:
            return
        self._arrive(sv)

    def _arrive(self, sv) -> None:
        """Fire the sensors (the median of each one's valid readings at rest), correct against the
        nearest node, turn the head to cancel the chassis's estimated angle."""
        ranges = []
        for k in range(len(sv.ranges_m)):
            got = [row[k] for row in self.readings if row[k] is not None]
            ranges.append(statistics.median(got) if got else None)
        k_xy, k_theta = self.gains(len(self.visits) + 1)
        o = self.robot.odometry
        if self.goal in self.unsurveyed:
            self.unsurveyed.discard(self.goal)
            # referred to the node from where the robot stopped (the head at zero while surveying);
            # a sensor with no valid reading at rest read no echo: the module's reach
            c, s = math.cos(o.theta_rad), math.sin(o.theta_rad)  # the field into the odometric frame
            f = self.field.latest
            self.map.record(self.goal, o.x_m, o.y_m, [self.ranges.reach_m if r is None else r for r in ranges],
                            [c * f[0] - s * f[1], s * f[0] + c * f[1]])
            k_xy = k_theta = 0.0
        node = self.map.nearest(o.x_m, o.y_m)
        pose, error = correct(Pose(o.x_m, o.y_m, o.theta_rad), self.map.nodes[node], ranges, self.field.latest,
                              k_xy=k_xy, k_theta=k_theta, sensor_heading_rad=sv.sensor_heading_rad)
        correction = (pose.x_m - o.x_m, pose.y_m - o.y_m, pose.theta_rad - o.theta_rad)
        read_at_steps = self.robot.head_steps
        heading_sensed = self.map.nodes[node].recorded_field is not None and self.field.latest is not None
        self.robot.reset_odometry(pose.x_m, pose.y_m, pose.theta_rad)
        self.head_target = max(-self.head_limit, min(self.head_limit, round(-pose.theta_rad / self.head_step_rad)))
        steps = self.head_target - self.robot.head_steps
        if steps:
            self.robot.step_head(steps)
        self.map.nodes[self.goal].visits += 1
        visit = Visit(len(self.visits) + 1, self.goal, sv.time_s, k_xy, k_theta, float(error[0]), float(error[1]),
                      math.degrees(error[2]), correction[0], correction[1], math.degrees(correction[2]),
                      pose.x_m, pose.y_m, math.degrees(pose.theta_rad), self.collided_since, read_at_steps,
                      heading_sensed)
        self.visits.append(visit)
        self.collided_since = self.leg_of_block_before = False
        self.goal, self.route, self.phase = None, [], "head"
        if self.on_visit is not None:
            self.on_visit(visit)
