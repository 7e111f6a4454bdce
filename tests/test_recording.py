"""The Rerun recording: the robot from its URDF moved by MuJoCo's joint values, the sonar and the
magnetometer under the head, the trajectory table beside it, read back without Rerun's extras."""

import csv
import math

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from twin.api import SynchroDrive
from twin.recording import HEAD, JOINTS, ROBOT, SIGNAL_DECIMATION, TRAJECTORY_COLUMNS, trajectories_path
from twin.runtime import CHIP_PERIOD_S

HEAD_ANGLE_RAD = 1.2


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A short recorded run in the rectangle-circle arena, started off its centre and turned: the head
    turned, a drive, a steer; the final state kept for comparison."""
    path = tmp_path_factory.mktemp("recording") / "recording.rrd"
    robot = SynchroDrive(arena="rectangle-circle", seed=1, start_pose=(0.85, -0.95, 0.6), record=path)
    robot.turn_head(HEAD_ANGLE_RAD)
    robot.drive(0.2)
    robot.steer(0.8)
    robot.run(0.5)
    twin = robot.twin
    final = {"time_s": twin.time_s, "qpos": twin.experimenter.truth.data.qpos.copy(), "chassis_xpos": twin.experimenter.truth.data.xpos[
        twin.experimenter.truth.model.body("chassis").id].copy(), "truth_xy": twin.experimenter.truth.xy, "truth_yaw": twin.experimenter.truth.yaw,
        "odometry": (twin.robot.odometry.x_m, twin.robot.odometry.y_m), "start": twin.experimenter.arena.start_pose,
        "joint_address": {name: int(twin.experimenter.truth.model.joint(name).qposadr[0]) for name in ("head", "steer_1", "root")}}
    robot.close()
    chunks = RrdReader(path).stream().to_chunks()
    return path, final, chunks


def _last(chunks, entity: str, column: str):
    """The latest sim_time (s) of one entity's temporal column, and the value there."""
    rows = []
    for c in chunks:
        if c.entity_path == entity and not c.is_static:
            batch = c.to_record_batch()
            nanoseconds = batch.column("sim_time").cast(pa.int64()).to_pylist()
            rows += zip((t / 1e9 for t in nanoseconds), batch.column(column).to_pylist())
    assert rows, entity
    return max(rows, key=lambda row: row[0])


def _static(chunks, entity: str, column: str):
    values = [c.to_record_batch().column(column).to_pylist() for c in chunks if c.entity_path == entity
              and c.is_static and column in c.to_record_batch().schema.names]
    assert values, (entity, column)
    return values[-1][-1]


def test_the_robot_is_its_urdf_with_a_transform_for_every_joint(recorded):
    _, _, chunks = recorded
    paths = {c.entity_path for c in chunks}
    assert _static(chunks, ROBOT, "CoordinateFrame:frame") == ["chassis"]  # the URDF's root link
    for link in ("chassis", "head", "wheel_1", "odometry_wheel"):
        assert any(p.startswith(f"{ROBOT}/visual_geometries/{link}/") for p in paths), link
    for joint in ("root", "head", "head_motor", "steer_1", "wheel_1", "drive_motor", "odometry_slide"):
        assert f"{JOINTS}/{joint}" in paths, joint


def test_the_joint_transforms_follow_mujoco(recorded):
    _, final, chunks = recorded
    qpos, address = final["qpos"], final["joint_address"]
    t, quaternion = _last(chunks, f"{JOINTS}/head", "Transform3D:quaternion")
    assert t == pytest.approx(final["time_s"], abs=1e-6)
    x, y, z, w = quaternion[0]
    assert x == pytest.approx(0, abs=1e-6) and y == pytest.approx(0, abs=1e-6)  # about the head's z axis
    angle = 2 * math.atan2(z, w)
    assert angle == pytest.approx(qpos[address["head"]], abs=1e-5)
    assert abs(angle - HEAD_ANGLE_RAD) < 0.05  # the head really turned
    _, frames = _last(chunks, f"{JOINTS}/root", "Transform3D:parent_frame")
    assert frames == ["tf#/world"]
    _, translation = _last(chunks, f"{JOINTS}/root", "Transform3D:translation")
    np.testing.assert_allclose(translation[0], final["chassis_xpos"], atol=1e-5)
    np.testing.assert_allclose(translation[0][:2], final["start"][:2], atol=0.3)  # off the arena's centre


def test_sonar_and_magnetometer_sit_in_the_heads_frame(recorded):
    _, _, chunks = recorded
    for n in range(1, 9):
        assert _static(chunks, f"{HEAD}/sonar/{n}", "CoordinateFrame:frame") == ["head"]
    assert _static(chunks, f"{HEAD}/magnetometer", "CoordinateFrame:frame") == ["head"]
    # sonar 1 faces along the head's x axis (model/robot.py): its beam runs from the housing outward
    _, strips = _last(chunks, f"{HEAD}/sonar/1", "LineStrips3D:strips")
    start, end = np.asarray(strips[0])
    assert start == pytest.approx([0.194, 0.0, 0.0437], abs=1e-4)
    direction = end - start
    assert direction[0] > 0.2 and abs(direction[1]) < 1e-6 and abs(direction[2]) < 1e-6


def test_the_chips_signals_reach_the_recording_through_the_bus(recorded):
    """The compiled loop's log of both chips, published on the bus's chip-signal topic, is every
    SIGNAL_DECIMATION-th chip sample to the end of the run."""
    _, final, chunks = recorded
    for entity in ("/signals/drive/position", "/signals/steering/command"):
        times = sorted(t for c in chunks if c.entity_path == entity and not c.is_static
                       for t in c.to_record_batch().column("sim_time").cast(pa.int64()).to_pylist())
        period = SIGNAL_DECIMATION * CHIP_PERIOD_S
        assert len(times) == pytest.approx(final["time_s"] / period, abs=2)
        assert times[-1] / 1e9 == pytest.approx(final["time_s"], abs=period)


def test_the_trajectory_table_holds_truth_and_odometry_at_every_pose(recorded):
    path, final, _ = recorded
    table = trajectories_path(path)
    assert table.name == "trajectories.csv"
    with table.open() as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == TRAJECTORY_COLUMNS
    times = [float(r["sim_time_s"]) for r in rows]
    assert times[0] == 0.0 and np.all(np.diff(times) > 0) and times[-1] == final["time_s"]
    assert len(rows) >= 25 * final["time_s"]
    last = rows[-1]
    assert (float(last["truth_x_m"]), float(last["truth_y_m"])) == tuple(float(v) for v in final["truth_xy"])
    assert float(last["truth_yaw_rad"]) == final["truth_yaw"]
    sx, sy, syaw = final["start"]
    ox, oy = final["odometry"]
    assert float(last["odometry_x_m"]) == pytest.approx(sx + math.cos(syaw) * ox - math.sin(syaw) * oy, abs=1e-12)
    assert float(last["odometry_y_m"]) == pytest.approx(sy + math.sin(syaw) * ox + math.cos(syaw) * oy, abs=1e-12)
    drift = np.hypot(float(last["odometry_x_m"]) - float(last["truth_x_m"]),
                     float(last["odometry_y_m"]) - float(last["truth_y_m"]))
    assert drift < 0.02  # both in the arena's frame: the odometry close to the truth
    moved = np.hypot(float(last["truth_x_m"]) - float(rows[0]["truth_x_m"]),
                     float(last["truth_y_m"]) - float(rows[0]["truth_y_m"]))
    assert moved > 0.1


@pytest.mark.parametrize("recording, table", [("recording.rrd", "trajectories.csv"),
                                              ("recording_host.rrd", "trajectories_host.csv"),
                                              ("square.rrd", "square_trajectories.csv")])
def test_the_tables_name_follows_the_recordings(tmp_path, recording, table):
    assert trajectories_path(tmp_path / recording) == tmp_path / table


def test_an_experiments_own_series_reach_its_twins_recording(tmp_path):
    """ExperimentContext.record_series: the experiment's traces under /signals/<group>/ on the
    twin's sim_time, in the recording of that twin (and nothing, without an error, when the run
    records none)."""
    from experiments.context import ExperimentContext
    from twin.runtime import TwinConfig

    context = ExperimentContext(tmp_path, progress=False)
    twin = context.make_twin(TwinConfig(arena="open"), "demo")
    twin.run_for(0.05)
    context.record_series(twin, "demo", [0.01, 0.02, 0.04], {"frame_yaw_deg": [0.5, -1.0, 2.0]})
    context.close()
    chunks = RrdReader(tmp_path / "recording.rrd").stream().to_chunks()
    assert _last(chunks, "/signals/demo/frame_yaw_deg", "Scalars:scalars") == (pytest.approx(0.04), [2.0])
    quiet = ExperimentContext(tmp_path / "none", rerun=False, progress=False)
    quiet.record_series(quiet.make_twin(TwinConfig(arena="open")), "demo", [0.0], {"x": [1.0]})
    assert not (tmp_path / "none").exists()
