"""§5.5.1-5.5.3 in the 2-D simulator, and the same mapping on the 2-D simulator and the twin."""

import pytest

from experiments.runner import run_experiment


@pytest.fixture(scope="module")
def linked(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch5_linking")
    return out, run_experiment("ch5-active-linking", out, quick=True, rerun=False, progress=False)


def test_the_map_grows_from_the_first_triangle(tmp_path):
    m = run_experiment("ch5-basic-map", tmp_path, quick=True, rerun=False, progress=False)
    s = m.snapshots
    assert s["0"].nodes == 3 and s["0"].links == 3 and s["0"].triangles == 1
    assert s["0"].nodes < s["60"].nodes < s["350"].nodes == m.nodes
    assert m.collisions == 0 and m.components == 1
    assert m.links_added is None and m.added is None  # no active linking in §5.5.1
    assert (tmp_path / "growth.png").stat().st_size > 10_000
    # the same run on the twin in the same room (shortened): it starts from a triangle and grows
    twin = m.twin
    assert twin.snapshots["0"].nodes == 3 and twin.nodes >= 3 and twin.sim_time_s >= 30.0
    assert twin.path_length_m > 0.5


def test_active_linking_adds_links_on_the_same_path(linked):
    _, m = linked
    plain = m.without_linking
    assert m.nodes == plain.nodes  # wander and avoid do not read the map: the same path
    assert m.links == plain.links + m.links_added and m.links_added > 0
    assert m.connectivity < plain.connectivity  # the branches joined: shorter paths through the map
    assert all(t % 50.0 == 0.0 for t, _ in m.added)  # every 50 s


def test_a_link_through_an_object_is_judged_illegal():
    from experiments.suite.ch5_objects import START_XY_M, crosses_object, environment
    from navigation.topomap import TopoMap

    env = environment()
    m = TopoMap(delta_m=0.4)
    ox, oy = START_XY_M
    for x, y in ((0.5, 2.4), (1.9, 2.4), (0.5, 1.4), (1.5, 1.4)):  # either side of the (1.2, 2.4) object; below it
        m.add_node(x - ox, y - oy, [1.0] * 8)
    assert crosses_object(env, m, (0, 1), START_XY_M)
    assert not crosses_object(env, m, (2, 3), START_XY_M)


def test_navigation_reaches_both_goals_and_back(tmp_path):
    m = run_experiment("ch5-navigation", tmp_path, quick=True, rerun=False, progress=False)
    nav = m.navigation
    assert nav.goals == 3 and nav.reached_goals == 3
    assert all(leg.collisions == 0 and leg.path_length_m > 0.5 for leg in nav.legs)
    assert nav.legs[0].goal_node == nav.legs[2].goal_node != nav.legs[1].goal_node
    assert (tmp_path / "navigation.png").stat().st_size > 10_000


def test_the_twins_objects_room_is_the_2d_map():
    """model/arenas.py's `objects` room and simulator2d/maps/objects.txt agree: a point inside an
    object or a wall on one is inside it on the other (the grid's origin is the room's corner)."""
    from experiments.suite.ch5_objects import environment
    from model.arenas import get_arena

    env, arena = environment(), get_arena("objects")

    def solid(x, y):  # in the arena's frame: inside a cylinder, or a wall's thickness
        if any((x - c.centre[0]) ** 2 + (y - c.centre[1]) ** 2 < c.radius_m ** 2 for c in arena.cylinders):
            return True
        return arena.blocks_segment((x - 0.13, y), (x + 0.13, y)) or arena.blocks_segment((x, y - 0.13), (x, y + 0.13))

    for x, y in ((-1.8, -0.1), (0.3, 0.9), (1.2, -1.3), (-1.0, -2.0), (2.2, 0.0)):
        assert solid(x, y) and env.occupied[env.cell_of(x + 3.0, y + 2.5)], (x, y)
    for x, y in ((-0.2, -0.5), (2.0, 1.5), (-2.5, 0.8)):
        assert not env.blocked(x + 3.0, y + 2.5) and not solid(x, y), (x, y)


def test_the_rasterised_arena_has_the_rectangles_free_area():
    from experiments.suite.compare_2d import arena_grid
    from model.arenas import RECT_X_M, RECT_Y_M, get_arena

    env, origin = arena_grid(get_arena("rectangle"))
    free = (~env.occupied).sum() * env.cell_m ** 2
    assert free == pytest.approx(RECT_X_M * RECT_Y_M, rel=0.08)
    assert not env.blocked(*origin) and env.blocked(origin[0] + RECT_X_M / 2 + 0.05, origin[1])


def test_the_same_mapping_on_both_simulators(tmp_path):
    m = run_experiment("compare-2d-twin", tmp_path, quick=True, rerun=False, progress=False)
    flat, twin = m.sim2d, m.twin
    assert flat.sim_time_s == pytest.approx(twin.sim_time_s, abs=0.6)
    assert flat.final_odometric_error_m < 1e-9 < twin.final_odometric_error_m  # the 2-D estimate is exact
    assert flat.valid_reading_fraction == 1.0 and 0.5 < twin.valid_reading_fraction <= 1.0
    assert flat.nodes >= 3 and twin.nodes >= 3
    assert (tmp_path / "compare.png").stat().st_size > 10_000
