"""Coverage of the map (§5.3, spec algorithms.md) and the coverage vector (§5.5.4, §8.3).

Each of a node's eight range readings is a circular sector (the beam's angle, radius the range).
An element of area belongs to the map if it lies within delta of some node. A node's coverage is
the covered part of its sectors' area; the map's is the mean over its nodes. The coverage vector
of a node points at its sector with the most uncovered area (the robot's "greatest free
segment", quantised to the eight sensor directions).

A direction in which a node has had no echo (navigation/topomap.py) is no sector at all: a sensor
whose module timed out cannot tell a surface too oblique or too close to echo from free space
to the module's reach, and read as free it pulls the coverage vector into whatever it missed
(CHOSEN; measured on the twin: the circle room's passage nodes storing the 10.5 m reach toward
the object a metre away held the robot there, and a rectangle run whose nodes stored it toward
a wall inside the long mode's 40 cm minimum range bumped that wall 65 times).

The sectors are integrated on a polar grid (area elements r dr dtheta); "within delta of some
node" is a query of a uniform spatial hash with delta-sized cells, so one element costs O(1) on
average and a node O(samples): the map's coverage is O(N), an update O(1) per node touched.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from navigation.topomap import SENSORS, TopoMap

BEAM_HALF_ANGLE_RAD = math.radians(12.6)  # the piston's first null at 50 kHz (twin/sensors/sonar.py)
SURROUNDINGS_DELTAS = 2.5
RADIAL_SAMPLES = 12
ANGULAR_SAMPLES = 5


class NodeIndex:
    """Nodes bucketed by delta-sized cells: which nodes lie within delta of a point."""

    def __init__(self, topomap: TopoMap):
        self.delta = topomap.delta_m
        self.cells: dict[tuple[int, int], list[tuple[float, float]]] = defaultdict(list)
        for n in topomap.nodes.values():
            self.cells[self._cell(n.x_m, n.y_m)].append((n.x_m, n.y_m))

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        return int(math.floor(x / self.delta)), int(math.floor(y / self.delta))

    def covered(self, x: float, y: float) -> bool:
        cx, cy = self._cell(x, y)
        d2 = self.delta * self.delta
        for i in (cx - 1, cx, cx + 1):
            for j in (cy - 1, cy, cy + 1):
                for nx, ny in self.cells.get((i, j), ()):
                    if (nx - x) ** 2 + (ny - y) ** 2 <= d2:
                        return True
        return False


def _sector_elements(range_m: float, direction: float, half_angle: float):
    """Centres and areas of the area elements of one sector."""
    dr = range_m / RADIAL_SAMPLES
    dtheta = 2 * half_angle / ANGULAR_SAMPLES
    for i in range(RADIAL_SAMPLES):
        r = (i + 0.5) * dr
        for j in range(ANGULAR_SAMPLES):
            theta = direction - half_angle + (j + 0.5) * dtheta
            yield r * math.cos(theta), r * math.sin(theta), r * dr * dtheta


def node_coverage(topomap: TopoMap, node_id: int, index: NodeIndex | None = None,
                  half_angle: float = BEAM_HALF_ANGLE_RAD) -> tuple[float, list[float]]:
    """(coverage in [0, 1], uncovered area of each sector within the node's surroundings, m^2).

    The coverage is over the whole sectors (§5.3) of the directions with an echo (module doc).
    The uncovered areas that steer the coverage vector count only the node's surroundings, out
    to SURROUNDINGS_DELTAS x delta (CHOSEN: the thesis's vector points at the part of a node's
    surroundings least covered; over whole sectors the longest view across the room always wins
    and the robot shuttles back and forth).
    """
    index = index or NodeIndex(topomap)
    node = topomap.nodes[node_id]
    covered_area, total_area = 0.0, 0.0
    uncovered = [0.0] * SENSORS
    reach = SURROUNDINGS_DELTAS * topomap.delta_m
    for k, (r, echoed) in enumerate(zip(node.ranges_m, node.echoed)):
        if r <= 0 or not echoed:
            continue
        direction = 2 * math.pi * k / SENSORS
        for dx, dy, area in _sector_elements(r, direction, half_angle):
            total_area += area
            if index.covered(node.x_m + dx, node.y_m + dy):
                covered_area += area
            elif dx * dx + dy * dy <= reach * reach:
                uncovered[k] += area
    return (covered_area / total_area if total_area else 1.0), uncovered


def coverage_vector(uncovered: list[float]) -> tuple[float, float]:
    """Unit vector (x, y) towards the sector with the most uncovered area; (0, 0) when none."""
    k = int(np.argmax(uncovered))
    if uncovered[k] <= 0:
        return 0.0, 0.0
    a = 2 * math.pi * k / SENSORS
    return math.cos(a), math.sin(a)


def map_coverage(topomap: TopoMap) -> tuple[float, dict[int, tuple[float, float]]]:
    """The map's coverage (mean over nodes) and every node's coverage vector."""
    if not topomap.nodes:
        raise ValueError("the map is empty")
    index = NodeIndex(topomap)
    values, vectors = [], {}
    for node_id in topomap.nodes:
        c, uncovered = node_coverage(topomap, node_id, index)
        values.append(c)
        vectors[node_id] = coverage_vector(uncovered)
    return float(np.mean(values)), vectors
