"""The odometric correction's reference: a node's data as first recorded at its own place (§8.2),
and the outlier test where one sensor alone opposes another (hand-built rooms, no twin)."""

import math

import numpy as np
import pytest

from navigation.correction import Pose, correct, sensed_displacement
from navigation.topomap import SENSORS, TopoMap

CIRCLE = (0.35, 0.15, 0.3)  # a round object (x, y, radius) in a 2 m by 2 m room


def ranges_in_room(x, y, circle=CIRCLE, half=1.0):
    """The eight ranges from (x, y): the room's walls, and the round object where a beam meets it
    (the object's face is oblique to most beams: the first-order shift r + d . u is not exact)."""
    cx, cy, radius = circle
    out = []
    for k in range(SENSORS):
        a = 2 * math.pi * k / SENSORS
        ux, uy = math.cos(a), math.sin(a)
        ts = [((half if u > 0 else -half) - p) / u for u, p in ((ux, x), (uy, y)) if abs(u) > 1e-9]
        # the beam p + t u meets the circle where t^2 + 2 t (u . (p - c)) + |p - c|^2 - r^2 = 0
        b = ux * (x - cx) + uy * (y - cy)
        c = (x - cx) ** 2 + (y - cy) ** 2 - radius ** 2
        if b * b - c >= 0 and -b - math.sqrt(b * b - c) > 0:
            ts.append(-b - math.sqrt(b * b - c))
        out.append(min(t for t in ts if t > 0))
    return out


def grown_node_below_the_object():
    """A map grown from the room's centre-left, a node made below-left of the object, then 60
    samples from up to 12 cm round it adapting its data (as mapping does while the robot passes)."""
    m = TopoMap(delta_m=0.3, epsilon=0.1, refer_to_node=True)
    m.update(-0.5, -0.5, ranges_in_room(-0.5, -0.5))
    made = None
    for i in range(1, 40):
        x, y = -0.5 + 0.015 * i, -0.5 + 0.0075 * i
        made = m.update(x, y, ranges_in_room(x, y)) or made
    node = m.nodes[made]
    rng = np.random.default_rng(0)
    for _ in range(60):
        x, y = node.x_m + rng.uniform(-0.12, 0.12), node.y_m + rng.uniform(-0.12, 0.12)
        if m.nearest(x, y) == made:
            m.update(x, y, ranges_in_room(x, y))
    return m, node


def test_a_node_keeps_its_first_record_while_its_data_adapt():
    m, node = grown_node_below_the_object()
    assert node.recorded_m == pytest.approx(ranges_in_room(node.x_m, node.y_m))
    assert np.max(np.abs(np.array(node.ranges_m) - node.recorded_m)) > 0.02  # the adapted data moved


def test_the_correction_reads_the_node_as_first_recorded():
    """On the node's own place, off by a few cm that the odometry does not know of, the error the
    correction sees is that offset: measured against the readings recorded there, not against
    data averaged from samples taken round it (spec algorithms.md: corrections are made towards
    the node's data as first recorded)."""
    m, node = grown_node_below_the_object()
    for true in ((0.03, -0.02), (-0.02, 0.025), (0.0, 0.0)):
        now = ranges_in_room(node.x_m + true[0], node.y_m + true[1])
        _, error = correct(Pose(node.x_m, node.y_m), node, now, k_xy=0.5)
        assert error[:2] == pytest.approx(true, abs=0.01)


def test_the_start_triangle_has_no_record_until_it_is_surveyed():
    """The start's readings were taken a circumradius from each start node: they are not its own.
    Until a survey stands on it and fires (TopoMap.record) the correction there says nothing."""
    m = TopoMap(delta_m=0.3, refer_to_node=True)
    m.update(0.0, 0.0, ranges_in_room(0.0, 0.0), [0.3, 0.1])
    assert all(n.recorded_m == [None] * SENSORS and n.recorded_field is None for n in m.nodes.values())
    node = m.nodes[0]
    pose, error = correct(Pose(node.x_m + 0.05, node.y_m), node, ranges_in_room(node.x_m, node.y_m), [0.3, 0.1])
    assert (pose.x_m, pose.y_m, pose.theta_rad) == (node.x_m + 0.05, node.y_m, 0.0) and not error.any()
    # surveyed from 2 cm east of the node: its own readings, referred to it over the 2 cm
    m.record(0, node.x_m + 0.02, node.y_m, ranges_in_room(node.x_m + 0.02, node.y_m), [0.3, 0.1])
    assert node.recorded_m == node.ranges_m and node.recorded_field == [0.3, 0.1]
    assert node.recorded_m[0] == pytest.approx(ranges_in_room(node.x_m, node.y_m)[0], abs=1e-9)


def test_a_bad_term_opposed_by_one_sensor_is_dropped():
    """Sensor 2 reads 21 cm short of what the node recorded (another part of a curved face); only
    sensor 6 opposes it on the y axis (sensor 5 had no echo at the node). A fit that judges each
    term by the fit it is part of splits the 21 cm between the two, 10-11 cm each, under the
    threshold; judged by the others' fit, sensor 2 goes and the offset is recovered."""
    node_ranges = ranges_in_room(0.0, -0.5, circle=(5.0, 5.0, 0.1))  # walls only
    node_ranges[5] = 10.5  # no echo
    true = (0.03, -0.02)
    now = ranges_in_room(true[0], -0.5 + true[1], circle=(5.0, 5.0, 0.1))
    now[2] -= 0.21
    d = sensed_displacement(node_ranges, now)
    assert d == pytest.approx(true, abs=0.015)


def test_a_pair_that_only_checks_each_other_says_nothing():
    """Only the four square sensors read; on the y axis sensors 2 and 6 disagree by 21 cm and
    nothing else sees y: the ranges cannot tell which is wrong, so neither is used, and with the
    two x terms alone there is no estimate (rather than a y split between them)."""
    node_ranges = ranges_in_room(0.0, 0.0, circle=(5.0, 5.0, 0.1))
    now = ranges_in_room(0.03, -0.02, circle=(5.0, 5.0, 0.1))
    now[2] -= 0.21
    for k in (1, 3, 5, 7):
        now[k] = None
    assert sensed_displacement(node_ranges, now) is None
