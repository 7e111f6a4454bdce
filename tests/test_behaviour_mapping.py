"""Behaviour-based mapping on the twin (quick), and the mapping code's isolation from the physics."""

import json
from pathlib import Path

import pytest

from experiments.runner import run_experiment
from navigation.topomap import TopoMap


def test_behaviour_mapping_grows_a_valid_map_on_the_twin(tmp_path):
    metrics = run_experiment("behaviour-mapping-rect", tmp_path, quick=True, rerun=False, progress=False)
    assert metrics.nodes > 3  # grown beyond the start triangle
    assert metrics.triangles >= metrics.nodes - 2
    saved = TopoMap.load(tmp_path / "map_rect.json", arena="rectangle")  # checks the mesh
    assert len(saved.nodes) == metrics.nodes
    # the start triangle was surveyed (stood on and fired) before exploring: each of its nodes
    # has a record of its own, every sensor's (an echo, or the reach where none came), and the field
    for n in (saved.nodes[i] for i in range(3)):
        assert all(r is not None for r in n.recorded_m) and n.recorded_field is not None
    growth = json.loads((tmp_path / "metrics.json").read_text())["growth"]
    assert growth[-1]["coverage"] > growth[0]["coverage"]
    assert (tmp_path / "map_rect.png").stat().st_size > 10_000


def test_mapping_starts_from_the_corner_where_walls_are_inside_the_minimum_range(tmp_path):
    """The circle variant starts 35 cm from two walls: some sensors never echo there. The map
    must still start and grow (it once waited for ever for eight valid readings)."""
    metrics = run_experiment("behaviour-mapping-circle", tmp_path, quick=True, rerun=False, progress=False)
    assert metrics.nodes > 3
    assert metrics.seam_links == 0  # scored round the object; 30 s at 8.5 cm/s cannot go round it (5.7 m)


def test_a_sensor_that_never_echoes_is_taken_as_blind_close_after_the_patience():
    from navigation.onboard.sensing import NO_ECHO_PATIENCE_ROUNDS, NO_ECHO_RANGE_M, LastValidRanges

    ranges = LastValidRanges()
    reading = [1.0] * 7 + [None]
    valid = [True] * 7 + [False]
    got = [ranges.update(reading, valid) for _ in range(NO_ECHO_PATIENCE_ROUNDS)]
    assert all(g is None for g in got[:-1])
    assert got[-1] == [1.0] * 7 + [NO_ECHO_RANGE_M]
    assert ranges.echoed == [True] * 7 + [False]  # the fill is flagged: the map does not read it as free
    assert ranges.update([2.0] * 8, [True] * 8) == [2.0] * 8  # a real reading replaces the fill
    assert ranges.echoed == [True] * 8


def test_an_old_reading_moves_with_the_odometry():
    """A wall 1 m east seen at x = 0; the robot drives 0.2 m east while that sensor's readings
    are rejected: the vector says 0.8 m, not the stale 1 m (sensor 0 faces east, 4 west)."""
    from navigation.onboard.sensing import LastValidRanges

    ranges = LastValidRanges()
    ranges.update([1.0] * 8, [True] * 8, 0.0, 0.0)
    got = ranges.update([None] * 8, [False] * 8, 0.2, 0.0)
    assert got[0] == pytest.approx(0.8) and got[4] == pytest.approx(1.2) and got[2] == pytest.approx(1.0)


def test_a_reading_carried_too_far_is_dropped_for_no_echo():
    """Carried beyond CARRY_LIMIT_M, a reading would stand for a surface the beam may no longer
    meet (and went negative on the twin): the sensor reads "no echo" until a new echo."""
    from navigation.onboard.sensing import CARRY_LIMIT_M, NO_ECHO_RANGE_M, LastValidRanges

    ranges = LastValidRanges()
    ranges.update([1.0] * 8, [True] * 8, 0.0, 0.0)
    got = ranges.update([None] * 8, [False] * 8, CARRY_LIMIT_M + 0.05, 0.0)
    assert got == [NO_ECHO_RANGE_M] * 8 and ranges.echoed == [False] * 8
    assert ranges.update([0.5] + [None] * 7, [True] + [False] * 7, CARRY_LIMIT_M + 0.05, 0.0)[0] == 0.5


def test_the_recording_holds_the_map_growing_beside_the_robot(tmp_path):
    import shutil
    import subprocess
    import sys

    run_experiment("behaviour-mapping-rect", tmp_path, quick=True, rerun=True, progress=False)
    viewer = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    printed = subprocess.run([viewer, "rrd", "print", str(tmp_path / "recording.rrd")], capture_output=True, text=True,
                             timeout=120)
    text = printed.stdout + printed.stderr
    assert "/world/map/nodes" in text and "/world/map/links" in text and "/world/robot/joints/root" in text
