"""Whether a map's links go round an object: the seam where its arms met (§8.3's ring round the
circular object, §8.4's two arms of the search). Scoring only: the object's centre comes from
the arena, which the robot's software never sees."""

from __future__ import annotations

import math

from model.arenas import Arena
from navigation.topomap import TopoMap


def seam_links(topomap: TopoMap, centre: tuple[float, float]) -> list[tuple[int, int]]:
    """The links where the map's arms met round a point (the object's centre, odometric
    frame): links (late, early) whose two nodes the map reached round opposite sides of it.
    Each node's path back to the start follows its link to the oldest node it is linked to;
    the angle that path turns round the point, carried over the link, differs from the
    other node's by a full turn. Empty: the map holds no loop of links round the point."""
    cx, cy = centre
    angle = {n: math.atan2(node.y_m - cy, node.x_m - cx) for n, node in topomap.nodes.items()}

    def turn(a: int, b: int) -> float:
        return (angle[b] - angle[a] + math.pi) % (2 * math.pi) - math.pi

    neighbours: dict[int, set[int]] = {n: set() for n in topomap.nodes}
    for a, b in topomap.links:
        neighbours[a].add(b)
        neighbours[b].add(a)
    lifted: dict[int, float] = {}
    for n in sorted(topomap.nodes):  # in the order made: each node's oldest neighbour is older
        older = [m for m in neighbours[n] if m < n and m in lifted]
        lifted[n] = lifted[min(older)] + turn(min(older), n) if older else angle[n]
    return sorted((max(a, b), min(a, b)) for a, b in topomap.links
                  if abs(lifted[a] + turn(a, b) - lifted[b]) > math.pi)


def seams_round_object(arena: Arena, topomap: TopoMap) -> int | None:
    """How many of ``topomap``'s links close a loop round the arena's first object (0: the map
    does not go round it), its nodes placed from the arena's start pose as the odometry places
    them (the start's yaw is 0 in every Chapter 8 room); None in a room without an object."""
    if not arena.cylinders:
        return None
    sx, sy = arena.start_pose[:2]
    cx, cy = arena.cylinders[0].centre
    return len(seam_links(topomap, (cx - sx, cy - sy)))
