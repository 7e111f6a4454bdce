"""The extrapolative topological map and A* on hand-built maps and samples."""

import json
import math
import random

import pytest

from navigation.astar import NoRoute, astar, path_length
from navigation.topomap import MapFileError, Node, TopoMap

R = [1.0] * 8


def test_start_is_an_equilateral_triangle_centred_on_the_robot():
    m = TopoMap(delta_m=0.4)
    m.start(1.0, 2.0, R)
    assert len(m.nodes) == 3 and len(m.links) == 3 and len(m.triangles) == 1
    xs = [n.x_m for n in m.nodes.values()]
    ys = [n.y_m for n in m.nodes.values()]
    assert sum(xs) / 3 == pytest.approx(1.0) and sum(ys) / 3 == pytest.approx(2.0)
    sides = [math.hypot(m.nodes[a].x_m - m.nodes[b].x_m, m.nodes[a].y_m - m.nodes[b].y_m) for a, b in m.links]
    assert sides == pytest.approx([0.4] * 3)


def test_a_node_is_made_only_beyond_delta_and_forms_a_triangle():
    m = TopoMap(delta_m=0.4, epsilon=0.0)
    m.start(0.0, 0.0, R)
    top = m.nearest(0.0, 1.0)  # the node at (0, 0.231)
    assert m.update(0.0, 0.231 + 0.39, R) is None  # 0.39 m from it: no node
    new = m.update(0.0, 0.231 + 0.41, [2.0] * 8)
    assert new == 3 and m.nodes[new].ranges_m == [2.0] * 8
    assert (top, new) in m.links or (new, top) in m.links
    assert len(m.triangles) == 2  # one node, two links, one new triangle
    m.check()


def test_the_nearest_node_adapts_by_epsilon_and_never_moves():
    m = TopoMap(delta_m=0.4, epsilon=0.25)
    m.start(0.0, 0.0, R)
    node = m.nearest(0.0, 0.2)
    x, y = m.nodes[node].x_m, m.nodes[node].y_m
    m.update(0.0, 0.2, [3.0] * 8)
    assert m.nodes[node].ranges_m == pytest.approx([1.5] * 8)  # 1 + 0.25 (3 - 1)
    assert (m.nodes[node].x_m, m.nodes[node].y_m) == (x, y)


def test_a_sample_without_an_echo_leaves_the_node_alone_and_a_first_echo_replaces_the_reach():
    m = TopoMap(delta_m=0.5, epsilon=0.1)
    heard = [True] * 7 + [False]
    m.update(0.0, 0.0, [1.0] * 7 + [10.5], echoed=heard)
    node = m.nodes[m.current]
    assert node.echoed == heard and node.ranges_m[7] == 10.5
    m.update(0.0, 0.0, [2.0] * 7 + [10.5], echoed=[False] * 8)  # no echo anywhere: nothing moves
    assert node.ranges_m == [1.0] * 7 + [10.5]
    m.update(0.0, 0.0, [2.0] * 8)  # echoes everywhere: adapt by epsilon, and take sensor 7's first
    assert node.ranges_m[:7] == pytest.approx([1.1] * 7) and node.ranges_m[7] == 2.0
    assert node.echoed == [True] * 8
    made = m.update(2.0, 0.0, [1.0] * 8, echoed=[False] + [True] * 7)  # a new node keeps its sample's flags
    assert m.nodes[made].echoed == [False] + [True] * 7
    with pytest.raises(ValueError, match="8 echo flags"):
        m.update(0.0, 0.0, [1.0] * 8, echoed=[True] * 7)


def test_link_on_traverse_links_two_unlinked_nodes_and_completes_a_triangle():
    m = TopoMap(delta_m=1.0, epsilon=0.0)
    for n, (x, y) in enumerate([(0, 0), (1, 0), (0.5, 0.87), (2, 0), (1.5, 0.87)]):
        m.nodes[n] = Node(n, x, y, list(R))
    for a, b in [(0, 1), (1, 2), (0, 2), (1, 3), (3, 4)]:
        m.link(a, b)
    m.triangles = {(0, 1, 2)}
    m.current = 2
    m.update(1.5, 0.87, R)  # from node 2 to node 4: not linked
    assert (2, 4) in m.links
    assert (1, 4) in m.links  # C = 1, the neighbour of 2 closest to 4
    assert (1, 2, 4) in m.triangles


def test_the_map_stays_a_valid_triangle_mesh_under_a_random_walk():
    rng = random.Random(4)
    m = TopoMap(delta_m=0.3, epsilon=0.1)
    x = y = 0.0
    m.update(x, y, R)
    for _ in range(3000):
        a = rng.uniform(0, 2 * math.pi)
        x, y = x + 0.05 * math.cos(a), y + 0.05 * math.sin(a)
        m.update(x, y, [rng.uniform(0.2, 3.0) for _ in range(8)])
        m.check()
    assert len(m.nodes) > 10


def brute_force_shortest(m: TopoMap, start: int, goal: int) -> float:
    """Bellman-Ford relaxation over every link."""
    dist = {n: math.inf for n in m.nodes}
    dist[start] = 0.0
    for _ in range(len(m.nodes)):
        for a, b in m.links:
            w = math.hypot(m.nodes[a].x_m - m.nodes[b].x_m, m.nodes[a].y_m - m.nodes[b].y_m)
            dist[b] = min(dist[b], dist[a] + w)
            dist[a] = min(dist[a], dist[b] + w)
    return dist[goal]


@pytest.mark.parametrize("seed", range(5))
def test_astar_finds_the_shortest_path_whenever_one_exists(seed):
    rng = random.Random(seed)
    m = TopoMap(delta_m=0.3)
    for n in range(40):
        m.nodes[n] = Node(n, rng.uniform(0, 3), rng.uniform(0, 3), list(R))
    for _ in range(70):
        a, b = rng.sample(range(40), 2)
        m.link(a, b)
    for goal in range(1, 40):
        best = brute_force_shortest(m, 0, goal)
        if math.isinf(best):
            with pytest.raises(NoRoute):
                astar(m, 0, goal)
        else:
            path = astar(m, 0, goal)
            assert path[0] == 0 and path[-1] == goal
            assert all((min(a, b), max(a, b)) in m.links for a, b in zip(path, path[1:]))
            assert path_length(m, path) == pytest.approx(best)


def test_astar_bad_input_is_clear():
    m = TopoMap(delta_m=0.3)
    m.start(0, 0, R)
    with pytest.raises(KeyError, match="no node 9"):
        astar(m, 0, 9)
    with pytest.raises(ValueError, match="empty"):
        TopoMap(delta_m=0.3).nearest(0, 0)
    with pytest.raises(ValueError, match="delta"):
        TopoMap(delta_m=0.0)


def test_save_and_load_round_trip_and_refuse_bad_files(tmp_path):
    m = TopoMap(delta_m=0.3, epsilon=0.2, arena="rectangle")
    rng = random.Random(1)
    x = y = 0.0
    for _ in range(400):
        x, y = x + rng.uniform(-0.05, 0.06), y + rng.uniform(-0.05, 0.06)
        m.update(x, y, [rng.uniform(0.2, 3.0) for _ in range(8)], [0.5, 0.0])
    path = m.save(tmp_path / "map.json")
    back = TopoMap.load(path, arena="rectangle")
    assert back.to_dict() == m.to_dict()
    with pytest.raises(MapFileError, match="of arena 'rectangle', not 'rectangle-circle'"):
        TopoMap.load(path, arena="rectangle-circle")
    data = json.loads(path.read_text())
    data["version"] = 99
    newer = tmp_path / "newer.json"
    newer.write_text(json.dumps(data))
    with pytest.raises(MapFileError, match="newer"):
        TopoMap.load(newer)
    broken = tmp_path / "broken.json"
    broken.write_text(path.read_text()[:200])
    with pytest.raises(MapFileError, match="corrupted"):
        TopoMap.load(broken)
    data = json.loads(path.read_text())
    for n in data["nodes"]:
        del n["echoed"]  # a version-2 file: every range stood on an echo
    data["version"] = 2
    older = tmp_path / "older.json"
    older.write_text(json.dumps(data))
    assert all(n.echoed == [True] * 8 for n in TopoMap.load(older).nodes.values())
    data["nodes"][0]["echoed"] = [1] * 8
    flags = tmp_path / "flags.json"
    flags.write_text(json.dumps(data))
    with pytest.raises(MapFileError, match="echoed must list 8 true/false flags"):
        TopoMap.load(flags)
    # the first record: the start triangle's unrecorded (null) ranges survive the round trip, and
    # a file from before version 4 reads its nodes' data as their record (what the correction read)
    assert back.nodes[0].recorded_m == [None] * 8 and back.nodes[5].recorded_m is not None
    data = json.loads(path.read_text())
    for n in data["nodes"]:
        del n["recorded_m"], n["recorded_field"]
    data["version"] = 3
    older.write_text(json.dumps(data))
    assert all(n.recorded_m == n.ranges_m and n.recorded_field == n.field for n in TopoMap.load(older).nodes.values())
    data["version"] = 4
    data["nodes"][0]["recorded_m"] = [-1.0] + [None] * 7
    older.write_text(json.dumps(data))
    with pytest.raises(MapFileError, match="node 0 has a negative recorded range"):
        TopoMap.load(older)
    data = json.loads(path.read_text())
    data["links"].append([0, 999])
    dangling = tmp_path / "dangling.json"
    dangling.write_text(json.dumps(data))
    with pytest.raises(MapFileError, match="bad link 0-999"):
        TopoMap.load(dangling)
