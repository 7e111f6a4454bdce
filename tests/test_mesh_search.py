"""The exhaustive mesh search (§8.4): candidate vertices, their status in a known box, and the
whole search on the 2-D simulator round an object."""

import math
from dataclasses import replace

import numpy as np
import pytest

from experiments.seams import seam_links
from experiments.suite.mesh_search import ROBOT_RADIUS_M, loop_margin
from model.arenas import Cylinder, get_arena
from navigation.mesh_search import (
    OBJECT_IN_THE_WAY, POTENTIAL, TRIANGLE_PRESENT, FreeSpaceReading, MeshSearch, MeshSearchError, apex, free_range,
    free_space,
)
from navigation.topomap import Node, TopoMap
from simulator2d.environment import GridEnvironment
from simulator2d.simulator import Demand, Simulator2D


def box_ranges(x, y, half=1.0):
    """The eight ranges from (x, y) to the walls of the box [-half, half]^2."""
    out = []
    for k in range(8):
        a = 2 * math.pi * k / 8
        c, s = math.cos(a), math.sin(a)
        tx = (half - x) / c if c > 1e-9 else ((-half - x) / c if c < -1e-9 else math.inf)
        ty = (half - y) / s if s > 1e-9 else ((-half - y) / s if s < -1e-9 else math.inf)
        out.append(min(tx, ty))
    return out


def two_node_map(y=0.0, half=1.0):
    m = TopoMap(delta_m=0.5)
    for n, (x, yy) in enumerate([(-0.25, y), (0.25, y), (0.0, y - 0.5 * math.sqrt(3) / 2)]):
        m.nodes[n] = Node(n, x, yy, box_ranges(x, yy, half))
    for a, b in [(0, 1), (1, 2), (0, 2)]:
        m.link(a, b)
    m.triangles.add((0, 1, 2))
    return m


def test_the_candidate_vertex_is_the_equilateral_apex_away_from_the_triangle():
    m = two_node_map()
    x, y = apex(m, 0, 1, 2)
    assert x == pytest.approx(0.0) and y == pytest.approx(0.5 * math.sqrt(3) / 2)  # above, node 2 is below
    for n in (0, 1):
        assert m.nodes[n].distance_to(x, y) == pytest.approx(0.5)


def test_free_range_along_a_sensor_axis_and_between_two():
    m = two_node_map()
    node = m.nodes[1]  # at (0.25, 0): 0.75 m to the right wall, 1 m to the top
    assert free_range(m, 1, node.x_m + 0.1, node.y_m) == pytest.approx(0.75)
    assert free_range(m, 1, node.x_m, node.y_m + 0.1) == pytest.approx(1.0)
    # between the 0 and 45 degree readings the polygon through their ends: here the right wall
    # (both ends lie on it), so at 20 degrees the free range is 0.75 / cos 20
    a = math.radians(20)
    assert free_range(m, 1, node.x_m + math.cos(a), node.y_m + math.sin(a)) == pytest.approx(0.75 / math.cos(a))


def test_the_free_space_readings_the_text_allows():
    """Node 1 at (0.25, 0) in the 2 m box reads 0.75 m at 0 degrees, 1.06 m at 45. At 20 degrees
    the polygon meets the right wall (0.75 / cos 20); the nearest beam is the 0-degree sensor's,
    at 30 degrees the 45-degree one's; the flanking minimum is the 0-degree reading either way.
    From the centre: each reading plus the face's distance."""
    m = two_node_map()
    node = m.nodes[1]

    def at(deg, reading):
        a = math.radians(deg)
        return free_range(m, 1, node.x_m + math.cos(a), node.y_m + math.sin(a), reading=reading)

    assert at(20, FreeSpaceReading("polygon")) == pytest.approx(0.75 / math.cos(math.radians(20)))
    assert at(20, FreeSpaceReading("nearest")) == pytest.approx(0.75)
    assert at(30, FreeSpaceReading("nearest")) == pytest.approx(0.75 * math.sqrt(2))
    assert at(30, FreeSpaceReading("flanking-min")) == pytest.approx(0.75)
    assert at(0, FreeSpaceReading("nearest", "centre", face_m=0.2)) == pytest.approx(0.95)
    assert at(0, FreeSpaceReading("polygon", "face", face_m=0.2)) == pytest.approx(0.75)  # the face's own reading
    for bad in ({"beam": "widest"}, {"range_from": "bumper"}, {"face_m": -0.1}):
        with pytest.raises(MeshSearchError):
            FreeSpaceReading(**bad)


def lattice_ring(hole: float, outer: float, gap: bool) -> TopoMap:
    """Unit triangles of a lattice between two circles round the origin, numbered outward from
    the first triangle as a search makes them; ``gap``: without those crossing the positive x
    axis (a horseshoe)."""
    e1, e2 = (1.0, 0.0), (0.5, math.sqrt(3) / 2)
    at = lambda n: (n[0] * e1[0] + n[1] * e2[0], n[0] * e1[1] + n[1] * e2[1])
    ok = lambda t: all(hole <= math.hypot(*at(n)) <= outer for n in t) and not (
        gap and any(at(n)[0] > 0 and abs(at(n)[1]) < 1.0 for n in t))
    first = tuple(sorted(((0, -3), (1, -3), (0, -2))))
    order, seen = [first], {first}
    for t in order:
        for i in range(3):
            a, b, c = t[i], t[(i + 1) % 3], t[(i + 2) % 3]
            other = tuple(sorted((a, b, (a[0] + b[0] - c[0], a[1] + b[1] - c[1]))))
            if other not in seen and ok(other):
                seen.add(other)
                order.append(other)
    m, ids = TopoMap(delta_m=1.0), {}
    for t in order:
        for n in t:
            if n not in ids:
                ids[n] = len(ids)
                m.nodes[ids[n]] = Node(ids[n], *at(n), [1.0] * 8)
        for i in range(3):
            m.link(ids[t[i]], ids[t[(i + 1) % 3]])
    return m


def test_the_seam_is_where_a_ring_of_triangles_closes_round_a_point():
    ring = lattice_ring(1.5, 3.2, gap=False)
    seam = seam_links(ring, (0.0, 0.0))
    assert seam and all(late > early for late, early in seam)
    assert seam_links(lattice_ring(1.5, 3.2, gap=True), (0.0, 0.0)) == []  # a horseshoe: the arms never met
    assert seam_links(ring, (10.0, 0.0)) == []  # a point outside the ring


def test_round_the_circle_no_lattice_of_the_search_keeps_the_robots_radius_from_every_surface():
    """Ch 8's room with the 60 cm-radius object at its centre: the side passages are 63 cm wide,
    and a strip of 25 cm triangles up them, with the start triangle pointing up, needs its nodes
    in a band 1.5 spacings (37.5 cm) wide: 10.9 cm of margin each side, under the robot's 20 cm
    radius. A 30 cm-radius object leaves 93 cm passages: room for the robot."""
    arena = get_arena("rectangle-circle")
    start = arena.start_pose[:2]
    tight = loop_margin(arena, 0.25, start)
    assert tight == pytest.approx(0.109, abs=0.002) and tight < ROBOT_RADIUS_M
    small = replace(arena, cylinders=(Cylinder("small", (0.0, 0.0), 0.30),))
    assert loop_margin(small, 0.25, start) > ROBOT_RADIUS_M


@pytest.mark.parametrize("y, expected", [(0.0, True), (0.3, True), (0.5, False)])
def test_the_free_space_test_in_a_known_box(y, expected):
    """The link's vertex lies 0.43 m above it; the box's top wall at y = 1. With the link at
    y = 0 or 0.3 the vertex (at 0.43 or 0.73) is 0.57 or 0.27 m clear of the wall: both nodes
    see free space towards it beyond 0.5 + 0.1. At y = 0.5 the vertex is 7 cm from the wall,
    under the 10 cm clearance: the nodes see 0.5 / sin 60 = 0.577 m that way, short of 0.6."""
    m = two_node_map(y)
    x, vy = apex(m, 0, 1, 2)
    assert free_space(m, 0, 1, x, vy, 0.1) is expected
    if not expected:
        assert free_range(m, 0, x, vy) == pytest.approx(0.5 / math.sin(math.radians(60)))


def test_status_flags_of_the_first_triangle_in_a_tight_box():
    """The start triangle's nodes hold the readings taken at its centre, so the vertices are
    tested from there: they lie 0.58 m from the centre, at 30 degrees off the walls' normals
    or on one. A 1.1 m box (walls 0.55 m off, 0.64 m at 30 degrees): no room for the clearance
    of 0.1. A 6 m box: room."""
    for half, status in ((0.55, OBJECT_IN_THE_WAY), (3.0, POTENTIAL)):
        search = MeshSearch(0.5, 0.1)
        search.step(0.0, 0.0, 0.0, box_ranges(0.0, 0.0, half))
        assert len(search.candidates) == 3
        assert {c.status for c in search.candidates.values()} == {status}


def test_a_vertex_where_a_node_already_is_closes_the_triangle():
    search = MeshSearch(0.5, 0.1)
    search.step(0.0, 0.0, 0.0, box_ranges(0.0, 0.0, 3.0))
    target = min(search.potential(), key=lambda c: c.link)
    nid = max(search.map.nodes) + 1
    search.map.nodes[nid] = Node(nid, target.x_m + 0.05, target.y_m, box_ranges(target.x_m, target.y_m, 3.0))
    search._refresh()
    assert target.status == TRIANGLE_PRESENT
    assert tuple(sorted((*target.link, nid))) in search.map.triangles
    search.map.check()


@pytest.mark.parametrize("spacing, clearance", [(0.0, 0.1), (-1.0, 0.1), (0.5, -0.1), (9.0, 2.0), (math.nan, 0.1)])
def test_a_spacing_or_clearance_that_cannot_work_is_a_clear_error(spacing, clearance):
    with pytest.raises(MeshSearchError):
        MeshSearch(spacing, clearance)


def room_with_object():
    grid = np.zeros((32, 24), dtype=bool)  # 3 m wide, 4 m high, cells of 12.5 cm
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = True
    grid[12:20, 9:15] = True  # a 0.75 x 1 m object in the middle
    return GridEnvironment(grid, cell_m=0.125, robot_radius_m=0.2)


def search(env, spacing, clearance, limit_s=3000.0):
    sim = Simulator2D(env, (0.6, 0.6), seed=0)
    ms = MeshSearch(spacing, clearance)
    reading = sim.sense()
    while reading.time_s < limit_s and not ms.complete:
        d = ms.step(reading.time_s, reading.x_m, reading.y_m, reading.ranges_m, reading.collided, power=0.25)
        reading = sim.act(Demand(d.direction_rad, d.power))
    return sim, ms


def test_the_search_maps_round_an_object_until_no_potential_vertex_remains():
    env = room_with_object()
    sim, ms = search(env, 0.25, 0.05)
    assert ms.complete and not ms.potential()
    ms.map.check()  # a valid triangle mesh, every node in a triangle
    # both arms went round the object: nodes on all four sides of it (object x 1.1-1.9, y 1.5-2.5)
    xy = [(n.x_m + 0.6, n.y_m + 0.6) for n in ms.map.nodes.values()]
    assert any(y > 2.7 for _, y in xy) and any(y < 1.3 for _, y in xy)
    assert any(x < 0.9 and 1.5 < y < 2.5 for x, y in xy) and any(x > 2.1 and 1.5 < y < 2.5 for x, y in xy)
    # no node inside the object or the walls (grown by the robot's radius)
    assert not any(env.blocked(x, y) for x, y in xy)
    assert sim.collisions <= 3  # the clearance keeps collisions rare; each one marks a vertex
    assert seam_links(ms.map, (1.5 - 0.6, 2.0 - 0.6))  # and met: links between nodes reached round opposite sides
    assert ms.log.vertices_made == len(ms.map.nodes) - 3


def test_a_collision_on_the_vertex_leg_marks_the_vertex_and_counts_once_per_contact():
    """§8.4's loop: a collision on the way to a potential vertex marks it object in the way (the
    loop's way of finding what the ranges did not show); a bumper held for several rounds while
    the wheels turn to back away is one collision, a fresh press another."""
    search = MeshSearch(0.5, 0.1)
    x = y = t = 0.0
    while search.phase != "vertex" and t < 600.0:  # stand on the start nodes, then leave for a vertex
        d = search.step(t, x, y, box_ranges(x, y, 3.0))
        x, y, t = x + 0.02 * d.power * math.cos(d.direction_rad), y + 0.02 * d.power * math.sin(d.direction_rad), t + 0.25
    target = search.target
    assert search.phase == "vertex" and target.status == POTENTIAL
    for _ in range(3):
        search.step(t, x, y, box_ranges(x, y, 3.0), collided=True)
        t += 0.25
    assert target.status == OBJECT_IN_THE_WAY and search.phase == "retreat"
    assert search.log.collisions == 1 and len(search.log.bumps) == 1
    bump = search.log.bumps[0]
    assert bump.phase == "vertex" and bump.vertex == (target.x_m, target.y_m)
    search.step(t, x, y, box_ranges(x, y, 3.0))
    search.step(t + 0.25, x, y, box_ranges(x, y, 3.0), collided=True)
    assert search.log.collisions == 2 and search.log.bumps[1].phase == "retreat" and search.log.bumps[1].vertex is None


def test_the_circle_room_rasterised_for_the_2d_simulator_is_free_round_its_object():
    """The room is filled from the robot's start, not the grid's centre, where the object stands."""
    from experiments.suite.compare_2d import arena_grid

    arena = get_arena("rectangle-circle")
    env, (ox, oy) = arena_grid(arena, 0.02)
    sx, sy = arena.start_pose[:2]
    assert not env.blocked(ox + sx, oy + sy)  # the start: 35 cm from two walls
    assert env.blocked(ox, oy)  # the object
    assert not env.blocked(ox - sx, oy - sy) and not env.blocked(ox, oy + 0.98)  # the far corner, above the object
