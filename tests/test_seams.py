"""Whether a map goes round the room's object (experiments/seams.py), and how the behaviour map's
and active linking's rows say it."""

import math

from experiments.figures import FigureReader
from experiments.seams import seams_round_object
from experiments.suite.active_linking import COMPARISONS, ActiveLinkingResult
from experiments.suite.behaviour_mapping import MappingResult, ring_clause, ring_words
from model.arenas import get_arena
from navigation.topomap import Node, TopoMap


def ring(centre: tuple[float, float], radius: float = 0.8, nodes: int = 12, closed: bool = True) -> TopoMap:
    """Nodes on a circle round ``centre`` (odometric frame), each linked to the one made before it
    and, where ``closed``, the last to the first."""
    m = TopoMap(delta_m=0.3)
    for i in range(nodes):
        a = 2 * math.pi * i / nodes
        m.nodes[i] = Node(i, centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), [1.0] * 8)
        if i:
            m.link(i - 1, i)
    if closed:
        m.link(nodes - 1, 0)
    return m


def test_a_map_goes_round_the_object_where_the_odometry_places_it_from_the_start():
    arena = get_arena("rectangle-circle")
    (sx, sy), (cx, cy) = arena.start_pose[:2], arena.cylinders[0].centre
    assert math.hypot(sx, sy) > 1.0  # the start is in a corner, far from the object at the room's centre
    round_it = (cx - sx, cy - sy)  # the object's centre in the map's frame
    assert seams_round_object(arena, ring(round_it)) == 1  # the one link that closes the ring
    assert seams_round_object(arena, ring(round_it, closed=False)) == 0  # a horseshoe round it
    assert seams_round_object(arena, ring((cx, cy))) == 0  # a ring round the arena's origin in the map's frame
    assert seams_round_object(get_arena("rectangle"), ring(round_it)) is None  # no object to go round


def test_the_rows_say_whether_the_ring_closed_and_how():
    mapping = lambda seams: FigureReader("behaviour-mapping-circle", MappingResult, {"seam_links": seams})
    assert ring_clause(mapping(3)) == "; the ring round the object closed (3 links)"
    assert ring_clause(mapping(0)) == "; the map does not go round the object"
    assert ring_clause(mapping(None)) == ""  # the rectangle: no object
    assert ring_clause(FigureReader("behaviour-mapping-circle", MappingResult, {})) == ""  # an older summary
    assert (ring_words(2), ring_words(0), ring_words(None)) == ("yes (2 links)", "no", "-")

    figures = {"nodes": 23, "components_before": 1, "links_added": 2, "illegal_links_added": 0}
    row = lambda before, after: COMPARISONS[0].twin(FigureReader(
        "active-linking", ActiveLinkingResult, figures | {"seam_links_before": before, "seam_links_after": after}))
    assert row(3, 3).endswith("; the map went round the object before linking")
    assert row(0, 1).endswith("; the links added close the map round the object")
    assert row(0, 0).endswith("; the map does not go round the object, before or after")
