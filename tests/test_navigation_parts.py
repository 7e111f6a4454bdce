"""Coverage, behaviours and odometric correction on hand-built configurations."""

import math

import numpy as np
import pytest

from navigation.behaviours import Gains, avoid, fuse, wander
from navigation.correction import Pose, correct, sensed_displacement
from navigation.coverage import coverage_vector, map_coverage, node_coverage
from navigation.topomap import Node, TopoMap


def lone_node(ranges, delta=0.5):
    m = TopoMap(delta_m=delta)
    m.nodes[0] = Node(0, 0.0, 0.0, list(ranges))
    return m


def test_coverage_of_a_lone_node_is_the_area_within_delta():
    assert node_coverage(lone_node([0.5] * 8), 0)[0] == pytest.approx(1.0)  # every sector inside delta
    # sectors of radius 1 m, covered out to 0.5 m: a quarter of their area
    assert node_coverage(lone_node([1.0] * 8), 0)[0] == pytest.approx(0.25)


def test_coverage_vector_points_at_the_greatest_free_sector():
    ranges = [0.3] * 8
    ranges[4] = 2.0  # a long free view to the west
    c, uncovered = node_coverage(lone_node(ranges), 0)
    assert coverage_vector(uncovered) == pytest.approx((-1.0, 0.0), abs=1e-9)
    # a second node to the west covers that view partly: the west still dominates, less free
    m = lone_node(ranges)
    m.nodes[1] = Node(1, -1.0, 0.0, [0.3] * 8)
    c2, uncovered2 = node_coverage(m, 0)
    assert c2 > c and uncovered2[4] < uncovered[4]


def test_a_direction_without_an_echo_neither_covers_nor_draws_the_coverage_vector():
    """A long value stored where no echo came (3 m west) would be the greatest free sector;
    flagged as no echo, the vector points at the longest echoed view (north)."""
    ranges = [0.3] * 8
    ranges[2], ranges[4] = 1.0, 3.0
    heard = lone_node(ranges)
    c_heard, uncovered_heard = node_coverage(heard, 0)
    assert coverage_vector(uncovered_heard) == pytest.approx((-1.0, 0.0), abs=1e-9)
    unheard = lone_node(ranges)
    unheard.nodes[0].echoed[4] = False
    c, uncovered = node_coverage(unheard, 0)
    assert coverage_vector(uncovered) == pytest.approx((0.0, 1.0), abs=1e-9)
    assert uncovered[4] == 0.0 and c > c_heard  # the unknown sector's area counts nowhere
    unheard.nodes[0].echoed = [False] * 8
    assert node_coverage(unheard, 0) == (1.0, [0.0] * 8)  # nothing known: nothing to cover


def test_map_coverage_rises_as_nodes_are_added():
    rng = np.random.default_rng(0)
    m = TopoMap(delta_m=0.4)
    m.start(0.0, 0.0, [1.5] * 8)
    first, _ = map_coverage(m)
    x = y = 0.0
    for _ in range(400):
        x, y = x + rng.uniform(-0.05, 0.06), y + rng.uniform(-0.05, 0.06)
        m.update(x, y, [1.5] * 8)
    later, vectors = map_coverage(m)
    assert later > first and set(vectors) == set(m.nodes)


def test_avoid_pushes_away_from_the_nearest_obstacle_and_balances_when_symmetric():
    ranges = [2.0] * 8
    ranges[0] = 0.3  # an obstacle close to the east
    v = avoid(ranges)
    assert v[0] < 0 and abs(v[1]) < 1e-9
    assert np.allclose(avoid([1.0] * 8), 0.0, atol=1e-12)
    assert np.allclose(avoid([None] * 8), 0.0)


def test_wander_deviates_within_36_degrees_and_fusion_weights_the_behaviours():
    rng = np.random.default_rng(1)
    angles = [math.atan2(*wander(0.0, rng)[::-1]) for _ in range(500)]
    assert max(abs(a) for a in angles) <= math.radians(36) + 1e-9
    d = fuse(np.array([1.0, 0.0]), np.array([0.0, 2.0]), np.zeros(2), Gains(wander=1.0, avoid=0.5))
    assert d.direction_rad == pytest.approx(math.pi / 4) and d.power == pytest.approx(1.0)


def square_room_ranges(x, y, half=1.0, half_y=None):
    """The eight ranges from (x, y) in a room of half-width ``half`` (and half-depth ``half_y``)."""
    half_y = half if half_y is None else half_y
    out = []
    for k in range(8):
        a = 2 * math.pi * k / 8
        dx, dy = math.cos(a), math.sin(a)
        ts = []
        if abs(dx) > 1e-9:
            ts.append(((half if dx > 0 else -half) - x) / dx)
        if abs(dy) > 1e-9:
            ts.append(((half_y if dy > 0 else -half_y) - y) / dy)
        out.append(min(t for t in ts if t > 0))
    return out


def test_sensed_displacement_recovers_an_offset_from_the_node():
    node_ranges = square_room_ranges(0.0, 0.0)
    d = sensed_displacement(node_ranges, square_room_ranges(0.1, -0.05))
    assert d == pytest.approx([0.1, -0.05], abs=0.03)


def test_correction_converges_on_a_known_offset():
    node = Node(0, 0.0, 0.0, square_room_ranges(0.0, 0.0), field=[0.5, 0.0])
    true_xy = np.array([0.12, -0.07])
    pose = Pose(0.0, 0.0, 0.0)  # the odometry believes it is on the node
    for _ in range(25):
        pose, error = correct(pose, node, square_room_ranges(*true_xy), [0.5, 0.0])
    assert np.hypot(pose.x_m - true_xy[0], pose.y_m - true_xy[1]) < 0.005
    # with the gains at zero nothing is corrected
    same, _ = correct(Pose(0.0, 0.0), node, square_room_ranges(*true_xy), None, k_xy=0.0, k_theta=0.0)
    assert (same.x_m, same.y_m) == (0.0, 0.0)


def test_angular_correction_from_the_magnetometer():
    node = Node(0, 0.0, 0.0, [1.0] * 8, field=[0.5, 0.0])
    turned = math.radians(10)  # the base has turned 10 degrees: the field appears turned -10
    field_now = [0.5 * math.cos(-turned), 0.5 * math.sin(-turned)]
    pose = Pose(0.0, 0.0, 0.0)
    for _ in range(20):
        pose, _ = correct(pose, node, [1.0] * 8, field_now)
    assert pose.theta_rad == pytest.approx(turned, abs=1e-3)


def test_active_linking_joins_branches_that_see_each_other():
    from navigation.linking import active_link, components, connectivity

    m = TopoMap(delta_m=0.4)
    # two branches round an object: 0-1-2 along y = 0 and 3-4 along y = 0.6, joined far away
    for n, (x, y) in enumerate([(0, 0), (0.4, 0), (0.8, 0), (0, 0.6), (0.4, 0.6), (3.0, 0.3)]):
        m.nodes[n] = Node(n, x, y, [1.0] * 8)
    for a, b in [(0, 1), (1, 2), (3, 4), (2, 5), (4, 5)]:
        m.link(a, b)
    before = connectivity(m)
    added = active_link(m)
    assert (0, 3) in added and (1, 4) in added  # straight up: within 3 delta, far through the map
    assert connectivity(m) < before
    assert components(m) == 1


def test_network_error_is_zero_where_the_node_was_made_and_drops_discontinuities():
    from navigation.linking import network_error

    m = TopoMap(delta_m=0.5)
    m.nodes[0] = Node(0, 0.0, 0.0, square_room_ranges(0.0, 0.0))
    assert network_error(m, 0.0, 0.0, square_room_ranges(0.0, 0.0)) == pytest.approx(0.0)
    # displaced 0.1 m east, the axis sensors agree after the shift; the diagonals less so
    assert network_error(m, 0.1, 0.0, square_room_ranges(0.1, 0.0)) < 0.05
    jumped = square_room_ranges(0.0, 0.0)
    jumped[2] = 5.0  # a door opening in the north beam: dropped, not swamping the rest
    assert network_error(m, 0.0, 0.0, jumped) == pytest.approx(0.0)


def _reference_linking(m):
    """The definitions read literally: every pair, A* for each (O(N^2) searches)."""
    from navigation.astar import NoRoute, astar, path_length
    from navigation.linking import FAR_THROUGH_MAP, NEAR_DELTAS, in_beams

    def through(i, j):
        try:
            return path_length(m, astar(m, i, j))
        except NoRoute:
            return math.inf

    conn = _reference_connectivity(m, through)
    added = []
    for i in sorted(m.nodes):
        for j in sorted(m.nodes):
            if j <= i or (i, j) in m.links:
                continue
            d = math.hypot(m.nodes[i].x_m - m.nodes[j].x_m, m.nodes[i].y_m - m.nodes[j].y_m)
            if d <= NEAR_DELTAS * m.delta_m and (in_beams(m, i, j) or in_beams(m, j, i)) and \
                    through(i, j) > FAR_THROUGH_MAP * d:
                m.link(i, j)
                added.append((i, j))
    return conn, added, _reference_connectivity(m, through)


def _reference_connectivity(m, through):
    from navigation.linking import in_beams

    ratios = [through(i, j) / math.hypot(m.nodes[i].x_m - m.nodes[j].x_m, m.nodes[i].y_m - m.nodes[j].y_m)
              for i in m.nodes for j in m.nodes if j > i and in_beams(m, i, j) and in_beams(m, j, i)]
    return sum(ratios) / len(ratios) if ratios else 1.0


@pytest.mark.parametrize("seed", range(6))
def test_fast_connectivity_and_active_linking_equal_the_literal_definitions(seed):
    """The k-d tree and bounded Dijkstra change the cost, not the answer."""
    import copy

    from navigation.linking import active_link, connectivity

    rng = np.random.default_rng(seed)
    m = TopoMap(delta_m=0.4)
    for n in range(40):
        m.nodes[n] = Node(n, float(rng.uniform(0, 4)), float(rng.uniform(0, 4)), list(rng.uniform(0.2, 2.5, 8)))
    for _ in range(60):
        a, b = (int(v) for v in rng.choice(40, 2, replace=False))
        if math.hypot(m.nodes[a].x_m - m.nodes[b].x_m, m.nodes[a].y_m - m.nodes[b].y_m) < 1.2:
            m.link(a, b)
    reference = copy.deepcopy(m)
    conn_ref, added_ref, conn_after_ref = _reference_linking(reference)
    fast = connectivity(m)
    assert fast == pytest.approx(conn_ref) or (math.isinf(fast) and math.isinf(conn_ref))
    assert active_link(m) == added_ref
    assert m.links == reference.links
    after = connectivity(m)  # finite for most seeds once the branches are linked
    assert after == pytest.approx(conn_after_ref) or (math.isinf(after) and math.isinf(conn_after_ref))


def test_the_scale_benchmark_runs_and_its_arena_has_the_right_ranges():
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "benchmarks"))
    try:
        from navigation_scale import lattice_map, room_ranges
    finally:
        sys.path.pop(0)
    r = room_ranges(2.0, 2.0)  # the middle of a 4 m room
    assert r[0] == pytest.approx(2.0) and r[2] == pytest.approx(2.0) and r[1] == pytest.approx(2 * math.sqrt(2))
    m = lattice_map(50)
    m.check(every_node_in_a_triangle=False)
    assert len(m.nodes) == 50 and len(m.links) > 100  # a lattice: about three links a node
    out = subprocess.run([sys.executable, str(root / "benchmarks" / "navigation_scale.py"), "--sizes", "20", "40"],
                         capture_output=True, text=True, check=True).stdout
    for row in ("map update", "coverage", "connectivity", "active linking", "A*"):
        assert row in out
    bad = subprocess.run([sys.executable, str(root / "benchmarks" / "navigation_scale.py"), "--sizes", "3"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "at least 10 nodes" in bad.stderr


def test_the_displacement_fit_drops_sensors_that_see_another_surface():
    """Two sensors now see a different surface (a door opened, an object in the beam); the fit
    drops them and still recovers the offset; with too few agreeing sensors it says nothing."""
    node_ranges = square_room_ranges(0.0, 0.0)
    now = square_room_ranges(0.08, 0.03)
    now[1], now[5] = now[1] - 0.6, now[5] + 0.9
    d = sensed_displacement(node_ranges, now)
    assert d == pytest.approx([0.08, 0.03], abs=0.03)
    # a reading at the sonar's reach is "no echo", not a range
    blind = [10.5] * 6 + now[6:]
    assert sensed_displacement(node_ranges, blind) is None
    assert sensed_displacement(node_ranges, [None] * 8) is None


def test_referring_readings_to_the_node_keeps_its_data_its_own():
    """With refer_to_node, readings taken off the node are shifted to it before adapting, so the
    node's data converge on what is seen at the node, not on what is seen 10 cm away."""
    def room(x, y):  # every beam meets the same wall near the nodes: the first-order shift holds
        return square_room_ranges(x, y, half=1.0, half_y=1.8)

    at = {True: None, False: None}
    for refer in (True, False):
        m = TopoMap(delta_m=0.4, epsilon=0.5, refer_to_node=refer)
        m.update(0.0, 0.0, room(0.0, 0.0))
        node = m.nearest(0.1, 0.0)
        n = m.nodes[node]
        for _ in range(20):  # samples 10 cm east of the node
            m.update(n.x_m + 0.1, n.y_m, room(n.x_m + 0.1, n.y_m))
        at[refer] = np.array(m.nodes[node].ranges_m) - np.array(room(n.x_m, n.y_m))
    # the node's own view along the sensors square to the walls (a beam meeting a wall
    # obliquely changes by d / cos(incidence), beyond the first-order shift: the diagonals)
    square = [0, 2, 4, 6]
    assert np.max(np.abs(at[True][square])) < 0.01
    assert np.max(np.abs(at[True])) < np.max(np.abs(at[False]))
    assert np.abs(at[False][[0, 4]]).min() > 0.05  # the cell's: 10 cm off along the east-west sensors


def test_unlinking_removes_the_link_and_its_triangles():
    m = TopoMap(delta_m=0.4)
    m.update(0.0, 0.0, [1.0] * 8)
    a, b = sorted(m.links)[0]
    assert m.unlink(a, b) and (a, b) not in m.links and not m.triangles
    assert not m.unlink(a, b)


def test_least_visited_is_the_least_visited_other_node():
    m = TopoMap(delta_m=0.4)
    m.update(0.0, 0.0, [1.0] * 8)
    for n, v in zip(sorted(m.nodes), (3, 1, 1)):
        m.nodes[n].visits = v
    first, second, third = sorted(m.nodes)
    assert m.least_visited() == second  # the lowest id among equals
    assert m.least_visited(exclude=second) == third
    assert TopoMap(delta_m=0.4).least_visited() is None
