"""The angular correction's error in its parts (experiments/heading.py; issue 25, item 1): the
head stepper's magnets as the sensor model has them, and the split of a run's visits."""

import math

import pytest

from experiments.heading import heading_parts, parts_per_visit, record_parts
from twin.sensors.magnetometer import Magnetometer, MagnetometerParams


def test_the_stepper_turns_the_field_by_its_share_in_each_state():
    """The field along the head's y axis (head at 0, north at 90 degrees): the magnets of states 0
    and 2 lie across it and turn it by -/+ atan(0.008 / 0.5); those of states 1 and 3 lie along it."""
    mag = Magnetometer((0.0, 0.5), MagnetometerParams(distortion_oe=0.0))
    share = math.atan2(0.008, 0.5)
    turned = [mag.stepper_angle_error_rad(0.0, 0.0, 0.0, state) for state in range(4)]
    assert turned == pytest.approx([-share, 0.0, share, 0.0], abs=1e-12)
    assert mag.stepper_angle_error_rad(0.3, 0.2, 0.0, 6) == pytest.approx(turned[2], abs=1e-3)  # the state is steps mod 4
    quiet = Magnetometer((0.0, 0.5), MagnetometerParams(stepper_field_oe=0.0))
    assert all(quiet.stepper_angle_error_rad(0.3, 0.2, 1.0, s) == pytest.approx(0.0, abs=1e-15) for s in range(4))


def _row(visit, node, error, stepper=0.0, steps=0, sensed=True):
    return {"visit": visit, "node": node, "head_steps": steps, "magnetometer_error_deg": error,
            "stepper_part_deg": stepper, "heading_sensed": sensed}


def test_a_visit_splits_into_its_nodes_record_the_stepper_and_a_residual():
    uncorrected = [_row(1, 0, 1.0), _row(2, 1, -2.0), _row(3, 0, 1.3), _row(4, 1, -2.2), _row(5, 0, 0.8),
                   _row(6, 0, 9.0, sensed=False), _row(7, 3, 1.0, sensed=False)]  # no field compared: no record
    assert record_parts(uncorrected) == {0: 1.0, 1: -2.1}
    corrected = [_row(6, 0, 1.0 - 0.9 + 0.05, -0.9, 1), _row(7, 1, -2.1 - 1.8 - 0.05, -1.8, 2), _row(8, 2, 4.0, 0.0, 2),
                 _row(9, 0, 7.0, -0.9, 1, sensed=False), _row(10, 3, 1.0, sensed=False)]
    rows = parts_per_visit(uncorrected, corrected)
    # node 2 has no record part (never visited without correction), nor node 3 (never sensed); visit 9 sensed nothing
    assert [r["visit"] for r in rows] == [6, 7]
    assert [r["residual_deg"] for r in rows] == pytest.approx([0.05, -0.05])
    parts = heading_parts(uncorrected, corrected)
    assert parts.visits == 2
    assert parts.rms_record_deg == pytest.approx(math.sqrt((1.0 + 2.1 ** 2) / 2))
    assert parts.rms_stepper_deg == pytest.approx(math.sqrt((0.9 ** 2 + 1.8 ** 2) / 2))
    assert parts.rms_residual_deg == pytest.approx(0.05)
    assert parts.rms_error_deg == pytest.approx(math.sqrt((0.15 ** 2 + 3.95 ** 2) / 2))


def test_no_shared_node_gives_no_parts_and_a_turned_head_without_correction_is_refused():
    assert heading_parts([_row(1, 0, 1.0)], [_row(2, 1, 0.5, -0.9, 1)]) is None
    with pytest.raises(ValueError, match="head at 3 steps"):
        record_parts([_row(1, 0, 1.0, -0.9, 3)])


def test_the_experimenters_stepper_part_is_what_the_robots_reading_shows():
    """On the twin at rest: the chassis-frame field the robot reads with the head two steps on
    (the stepper's state 2) turns from the one read at step 0 by the difference of the
    experimenter's stepper parts (and not by the head's own turn, which the reader takes out)."""
    from navigation.onboard.sensing import FieldReader
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="open", seed=0))
    reader = FieldReader(twin.robot)
    heading, predicted = {}, {}
    for steps in (0, 2):
        if steps:
            twin.step_head(steps)
            twin.run_for(0.5)
        angles = []
        for _ in range(6):  # the counts' quantisation averaged down
            reader.request(twin.robot.constants.head_step_rad * twin.hardware.head.step_index)
            twin.run_for(0.1)
            angles.append(math.degrees(math.atan2(reader.latest[1], reader.latest[0])))
        heading[steps] = sum(angles) / len(angles)
        predicted[steps] = twin.experimenter.stepper_field_error_deg(twin.hardware.head.step_index % 4)
    expected = predicted[2] - predicted[0]
    assert abs(expected) > 1.0  # the magnets of states 0 and 2 pull the field opposite ways
    assert heading[2] - heading[0] == pytest.approx(expected, abs=0.12)  # measured: 1.80 against 1.83


def test_a_visit_at_a_node_with_the_head_turned_is_scored_as_the_stepper_part_alone():
    """A node recorded at rest with the head at 0; the head then turned 2 steps and the robot's
    own correction run against the node, the chassis unmoved: the magnetometer's error the
    scorer gives is the stepper part (its sign the correction's), nothing of it a record."""
    from experiments.visits import truth_scorer
    from navigation.correction import Pose, correct
    from navigation.onboard.sensing import FieldReader
    from navigation.onboard.visiting import Visit
    from navigation.topomap import TopoMap
    from twin.runtime import Twin, TwinConfig

    twin = Twin(TwinConfig(arena="open", seed=0))
    reader = FieldReader(twin.robot)

    def read() -> list[float]:
        got = []
        for _ in range(6):
            reader.request(twin.robot.constants.head_step_rad * twin.hardware.head.step_index)
            twin.run_for(0.1)
            got.append(reader.latest)
        return [sum(f[0] for f in got) / len(got), sum(f[1] for f in got) / len(got)]

    m = TopoMap(delta_m=0.3)
    node = m.add_node(0.0, 0.0, [1.0] * 8)
    m.record(node, 0.0, 0.0, [1.0] * 8, read())
    rows: list[dict] = []
    score = truth_scorer(twin, rows)
    twin.step_head(2)
    twin.run_for(0.5)
    _, error = correct(Pose(0.0, 0.0), m.nodes[node], [1.0] * 8, read(), k_xy=0.5, k_theta=0.5)
    score(Visit(1, node, twin.time_s, 0.5, 0.5, 0.0, 0.0, math.degrees(error[2]), 0.0, 0.0,
                0.5 * math.degrees(error[2]), 0.0, 0.0, 0.5 * math.degrees(error[2]), False, twin.hardware.head.step_index, True))
    row = rows[0]
    assert abs(row["stepper_part_deg"]) > 1.0
    assert row["magnetometer_error_deg"] == pytest.approx(row["stepper_part_deg"], abs=0.12)


def test_the_navigation_row_gives_the_parts_where_the_figures_have_them():
    from experiments.heading import heading_clause
    from experiments.registry import SUITE

    reader = SUITE["behaviour-navigation-circle"].reader
    parts = {"heading.visits": 60, "heading.rms_error_deg": 1.5, "heading.rms_record_deg": 1.17,
             "heading.rms_stepper_deg": 0.68, "heading.rms_residual_deg": 0.12}
    clause = heading_clause(reader(parts))
    assert "1.50 degrees rms" in clause and "records (1.17 rms)" in clause and "state (0.68 rms)" in clause
    assert clause.endswith("residual of 0.12")
    assert heading_clause(reader({"heading": None})) == ""  # no corrected visit sensed the angle at a shared node
