"""Navigation on behaviour-made maps and active linking on the twin (shortened), and the
robot's side of the visiting code kept apart from the ground truth."""

import csv
import math

import pytest

from experiments.runner import run_experiment


def test_navigation_on_the_rectangle_map_scores_both_blocks(tmp_path):
    m = run_experiment("behaviour-navigation-rect", tmp_path, quick=True, rerun=False, progress=False)
    assert m.mapping.nodes > 3
    for key in ("without_correction", "with_correction"):
        n = getattr(m, key)
        assert n.visits == 3 and n.collision_visit is None
        assert n.max_true_error_m < 0.1 and n.max_true_angle_error_deg < 5.0
        rows = list(csv.DictReader(open(tmp_path / f"visits_{key}.csv")))
        assert len(rows) == 3
    rows = list(csv.DictReader(open(tmp_path / "visits_without_correction.csv")))
    # no correction: the estimate is left as it was (the correction column is zero)
    assert all(float(r["correction_x_m"]) == 0.0 and float(r["correction_theta_deg"]) == 0.0 for r in rows)
    later = list(csv.DictReader(open(tmp_path / "visits_with_correction.csv")))
    assert [int(r["visit"]) for r in later] == [4, 5, 6] and all(float(r["k_xy"]) == 0.5 for r in later)
    assert any(float(r["correction_x_m"]) != 0.0 for r in later)


def test_active_linking_experiment_reports_and_plots(tmp_path):
    m = run_experiment("active-linking", tmp_path, quick=True, rerun=False, progress=False)
    assert m.components_after <= m.components_before
    assert m.links_added == len(m.added) and m.illegal_links_added == len(m.illegal)
    assert m.connectivity_after <= m.connectivity_before + 1e-9
    assert m.seam_links_after >= m.seam_links_before == 0  # linking only adds; 30 s cannot go round the object
    assert (tmp_path / "active_linking.png").stat().st_size > 10_000


def test_a_link_is_illegal_when_it_crosses_the_object_or_a_wall():
    from experiments.suite.active_linking import illegal
    from model.arenas import get_arena
    from navigation.topomap import TopoMap

    arena = get_arena("rectangle-circle")
    m = TopoMap(delta_m=0.3)
    for x, y in ((-0.9, 0.0), (0.9, 0.0), (-0.9, 0.9), (0.9, 0.9), (2.0, 0.9)):
        m.add_node(x, y, [1.0] * 8)
    links = [(0, 1), (2, 3), (3, 4)]  # through the object; beside it; through the east wall
    assert illegal(m, links, arena, (0.0, 0.0)) == [(0, 1), (3, 4)]
    assert illegal(m, [(0, 1)], arena, (0.0, 1.0)) == []  # placed 1 m up, it passes above


def test_the_field_reader_turns_the_heads_field_into_the_chassis_frame():
    """The field along the head's axes, turned by the head's angle: the same world field read
    with the head at 0 and at 90 degrees gives the same chassis-frame vector."""
    from navigation.onboard.sensing import FieldReader
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="open", seed=0))
    reader = FieldReader(twin.robot)
    got = []
    for steps in (0, 120):  # 120 steps of 0.75 degrees: 90 degrees
        if steps:
            twin.step_head(steps)
            twin.run_for(1.5)
        reader.request(math.radians(0.75 * twin.hardware.head.step_index))
        twin.run_for(0.1)
        got.append(reader.latest)
    assert math.hypot(*got[0]) == pytest.approx(0.5, abs=0.05)  # the Earth's field
    heading = [math.degrees(math.atan2(f[1], f[0])) for f in got]
    assert heading[0] == pytest.approx(90.0, abs=4.0)  # the arena's magnetic north: +y
    assert heading[1] == pytest.approx(heading[0], abs=3.0)


def test_three_bumps_on_one_leg_remove_its_link_and_re_plan():
    """A link that crosses an object: the robot bumps, backs off, tries again; at the third
    bump on that leg the link is removed and the route re-planned round the other way."""
    from navigation.onboard.behaviour import BACK_OFF_ROUNDS
    from navigation.onboard.visiting import LEG_COLLISIONS_TO_UNLINK, NodeVisitor, in_turn
    from navigation.topomap import TopoMap
    from twin.host import SensorVector
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="open", seed=0))
    m = TopoMap(delta_m=0.4)
    for x, y in ((0.0, 0.0), (0.8, 0.0), (0.4, 0.4)):  # 0-1 direct, or round by 2
        m.add_node(x, y, [1.0] * 8)
    for a, b in ((0, 1), (0, 2), (1, 2)):
        m.link(a, b)
    robot = NodeVisitor(twin.robot, m, in_turn([1]), 1, lambda v: (0.0, 0.0))

    def round_at(x, bumped):
        sv = SensorVector(0.0, [1.0] * 8, [True] * 8, x, 0.0, 0.0, 0.0, 0b1 if bumped else 0)
        return robot.demand(sv, [1.0] * 8, bumped)

    d = round_at(0.0, False)  # at node 0, for node 1 straight along the link
    assert robot.route == [0, 1] or robot.route == [1]
    assert abs(d.direction_rad) < 1e-9
    for bump in range(LEG_COLLISIONS_TO_UNLINK):
        d = round_at(0.3, True)
        assert d.power > 0 and abs(abs(d.direction_rad) - math.pi) < 1e-9  # backing off, away from sensor 0
        for _ in range(BACK_OFF_ROUNDS - 1):
            round_at(0.3, False)
    assert robot.removed_links == [(0, 1)] and (0, 1) not in m.links
    assert robot.route[-1] == 1 and 2 in robot.route  # round by node 2


def test_a_visit_says_whether_it_sensed_the_angle_and_where_the_head_stood():
    """Arriving at a node that holds no recorded field, the correction has no angle to compare:
    the visit says so (experiments/heading.py leaves such visits out); with a field it sensed
    one. Either way the visit gives the head's steps as they were at the readings, before it
    turns to cancel the new estimate."""
    from navigation.onboard.visiting import NodeVisitor, in_turn
    from navigation.topomap import TopoMap
    from twin.host import SensorVector
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="open", seed=0))
    twin.step_head(3)
    twin.run_for(0.5)
    sensed = []
    for field in (None, [0.0, 0.5]):
        m = TopoMap(delta_m=0.4)
        node = m.add_node(0.0, 0.0, [1.0] * 8, field)
        visits = []
        robot = NodeVisitor(twin.robot, m, in_turn([node]), 1, lambda v: (0.5, 0.5), on_visit=visits.append)
        robot.field.latest = [0.05, 0.5]  # a reading turned about 6 degrees from the record
        robot.goal, robot.readings = node, [[1.0] * 8]
        robot._arrive(SensorVector(0.0, [1.0] * 8, [True] * 8, 0.0, 0.0, 0.0, 0.0))
        assert visits[0].head_steps == 3
        sensed.append((visits[0].heading_sensed, visits[0].error_theta_deg != 0.0))
    assert sensed == [(False, False), (True, True)]


def test_a_collision_that_ends_a_block_is_not_the_next_blocks():
    """§8.3's rectangle: a collision without correction ends that block, and the robot goes on
    with correction from the leg it was on. That leg's contacts are the block before's: the
    next visit's record carries none of them, however the bumper chatters as the robot backs off
    (it once counted the same bump in both blocks); the leg after carries its own."""
    from navigation.onboard.visiting import NodeVisitor, in_turn
    from navigation.topomap import TopoMap
    from twin.host import SensorVector
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="open", seed=0))
    m = TopoMap(delta_m=0.4)
    node = m.add_node(0.0, 0.0, [1.0] * 8, [0.0, 0.5])
    visits = []
    robot = NodeVisitor(twin.robot, m, in_turn([node]), 2, lambda v: (0.5, 0.5), on_visit=visits.append)
    bumped = SensorVector(0.0, [1.0] * 8, [True] * 8, 0.0, 0.0, 0.0, 0.0, 0b1)
    clear = SensorVector(0.0, [1.0] * 8, [True] * 8, 0.0, 0.0, 0.0, 0.0)

    def arrive() -> bool:
        robot.goal, robot.readings = node, [[1.0] * 8]
        robot._arrive(clear)
        return visits[-1].collided

    robot.demand(bumped, [1.0] * 8, True)
    assert robot.collided_since
    robot.begin_block()
    for sv, pressed in ((bumped, True), (clear, False), (bumped, True)):  # pressed, released, pressed again
        robot.demand(sv, [1.0] * 8, pressed)
    assert not arrive()
    robot.demand(bumped, [1.0] * 8, True)  # a contact on the next leg
    assert arrive()
