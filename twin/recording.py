"""Rerun recording of a twin run: optional, headless (to a .rrd file), never changing results.

Entity tree (after Rerun's examples): ``/world/arena/<geom>`` static; ``/world/robot`` the robot
from its URDF (``model/urdf.py``, logged by ``rerun.urdf``: ``visual_geometries/<link>/<geom>``
and ``collision_geometries/...``, hidden in the blueprint), moved by one transform per joint at
each recorded step, ``/world/robot/joints/<joint>`` (MuJoCo's joint values through the URDF's
joints; ``root`` places the chassis in the world); ``/world/robot/head/sonar/<n>`` beams (green
accepted, red rejected, grey first reading or no echo) with their echo points, and
``/world/robot/head/magnetometer`` the field the head measured, both in the head's frame (sent
in columns, SONAR_BATCH readings at a time); ``/world/paths/truth/<k>`` and
``/world/paths/odometry/<k>`` (the paths in pieces of PATH_PIECE_S, so that logging them costs
linear, not quadratic, time); ``/signals/<chip>/<signal>`` the chips' command, position, error,
motor command and PWM, and ``/signals/magnetometer/A|B`` its counts, as time series (the chips'
sent in columns, a batch at a time); an experiment's own series (:meth:`Recorder.send_series`)
under ``/signals/<its name>``; every topic of the twin's bus that names a ``series``
(twin/events.py: a component's, such as a sensor a configuration adds) as one scalar series per
field, ``<series>/<field>``, with no code here per topic. Simulated time is the ``sim_time``
timeline. The recorder hears the twin through the faces' channels of its bus (the chips'
signals, the readings, the magnetometer's counts) and stops listening when it closes.

Beside the recording, a plain table of the truth's and the odometry's poses at POSE_RATE_HZ
(:func:`trajectories_path`; columns TRAJECTORY_COLUMNS), readable without Rerun.

It only reads the twin's state; it draws no random numbers. Its periodic work runs as observer
events of the scheduler (the compiled loop runs between them).
"""

from __future__ import annotations

import csv
import math
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.urdf as rru

from model.urdf import robot_urdf
from twin.runtime import Twin
from twin.scheduler import Scheduler
from twin.sensors.magnetometer import SENSOR_A, SENSOR_B, THESIS_COEFFICIENTS, field_from_counts

APP_ID = "durham_synchro_twin"
POSE_RATE_HZ = 25.0
SIGNAL_DECIMATION = 5  # every 5th chip sample: 98 Hz (noted by the compiled loop itself)
SIGNAL_BATCH = 512  # samples buffered before they are sent as columns
POSE_BATCH = 250  # poses (10 s) buffered likewise
PATH_PIECE_S = 10.0  # the paths are logged in pieces of this much simulated time
PATH_RATE_HZ = 2.0  # the present piece re-logged this often (its points kept at POSE_RATE_HZ)
SONAR_BATCH = 512  # readings buffered before they are sent as columns (each send has a fixed cost)
SERIES_BATCH = 512  # a series topic's events buffered likewise
NO_ECHO_BEAM_M = 0.3  # a reading with no echo is drawn as a grey line this long from the transducer
SIGNALS = ("command", "position", "error", "motor_command", "pwm")
SIGNAL_COLOURS = {"command": (40, 120, 255), "position": (255, 140, 0), "error": (200, 0, 0),
                  "motor_command": (0, 160, 0), "pwm": (120, 120, 120)}
_URDF_PREFIX, _URDF_NAME = "world", "robot"  # rerun.urdf logs the robot at /<prefix>/<robot's name>
ROBOT = f"/{_URDF_PREFIX}/{_URDF_NAME}"
JOINTS = f"{ROBOT}/joints"  # one entity per joint: its transform over time
HEAD = f"{ROBOT}/head"  # what the head carries (the sonar, the magnetometer), in its link's frame
WORLD_FRAME = "tf#/world"  # Rerun's implicit frame of the /world entity
OPEN_VIEW_RADIUS_M = 2.0  # the 3-D view's reach on an open floor (no walls to frame it)
TRAJECTORY_COLUMNS = ("sim_time_s", "truth_x_m", "truth_y_m", "truth_yaw_rad",
                      "odometry_x_m", "odometry_y_m", "odometry_theta_rad")
_GREY, _GREEN, _RED = (160, 160, 160), (0, 180, 0), (220, 0, 0)


def trajectories_path(recording: Path) -> Path:
    """The trajectory table beside a recording: ``recording.rrd`` -> ``trajectories.csv``,
    ``recording_<label>.rrd`` -> ``trajectories_<label>.csv``, ``<name>.rrd`` ->
    ``<name>_trajectories.csv``."""
    stem = recording.stem
    name = "trajectories" + stem[len("recording"):] if stem.startswith("recording") else f"{stem}_trajectories"
    return recording.with_name(name + ".csv")


def _xyzw(wxyz) -> list[float]:
    w, x, y, z = (float(v) for v in wxyz)
    return [x, y, z, w]


def _rgba(rgba) -> list[int]:
    return [int(255 * max(0.0, min(1.0, float(c)))) for c in rgba]


def _log_geom(rec: rr.RecordingStream, path: str, model: mujoco.MjModel, g: int) -> None:
    kind = model.geom_type[g]
    size = model.geom_size[g]
    pos = model.geom_pos[g].tolist()
    quat = [rr.Quaternion(xyzw=_xyzw(model.geom_quat[g]))]
    colour = [_rgba(model.geom_rgba[g])]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        rec.log(path, rr.Boxes3D(half_sizes=[size.tolist()], centers=[pos], quaternions=quat, colors=colour,
                                 fill_mode="solid"), static=True)
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        rec.log(path, rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[pos], quaternions=quat,
                                     colors=colour), static=True)
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        rec.log(path, rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], centers=[pos], colors=colour, fill_mode="solid"),
                static=True)


def _log_robot(rec: rr.RecordingStream, twin: Twin) -> rru.UrdfTree:
    """The robot's URDF (made from the same description as the twin's model) logged through
    ``rerun.urdf``: its geometry and rest-pose joint transforms, static, under ROBOT."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "robot.urdf"
        path.write_text(robot_urdf(twin._scene.description, name=_URDF_NAME))
        tree = rru.UrdfTree.from_file_path(path, _URDF_PREFIX, static_transform_entity_path=f"{JOINTS}/rest_pose")
    tree.log_urdf_to_recording(rec)
    return tree


def _site_in_body(model: mujoco.MjModel, name: str) -> tuple[str, np.ndarray, np.ndarray]:
    """A site's body (its URDF link) and its position and rotation matrix in that body's frame."""
    site = model.site(name)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, site.quat)
    return model.body(int(site.bodyid[0])).name, site.pos.copy(), rot.reshape(3, 3)


def arena_radius_m(model: mujoco.MjModel) -> float:
    """How far the arena's geoms reach from its centre (OPEN_VIEW_RADIUS_M on an open floor)."""
    reach = [float(np.linalg.norm(model.geom_pos[g][:2]) + model.geom_size[g].max()) for g in range(model.ngeom)
             if model.geom_bodyid[g] == 0 and model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE]
    return max(reach, default=OPEN_VIEW_RADIUS_M)


def blueprint(view_radius_m: float, series: tuple[str, ...] = ()) -> rrb.Blueprint:
    """The layout the recording opens on: the 3-D view from above the arena's south side,
    looking down on its centre over the walls (the URDF's collision geometry hidden), beside
    the drive chip, the steering chip, the magnetometer's counts and a view of each of the
    ``series`` entity paths (the bus's topics that name one)."""
    eye = rrb.EyeControls3D(position=[0.0, -view_radius_m, 1.6 * view_radius_m], look_target=[0.0, 0.0, 0.0],
                            eye_up=[0.0, 0.0, 1.0])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="robot and arena", eye_controls=eye,
                              overrides={f"{ROBOT}/collision_geometries": rrb.EntityBehavior(visible=False)}),
            rrb.Vertical(rrb.TimeSeriesView(origin="/signals/drive", name="drive chip"),
                         rrb.TimeSeriesView(origin="/signals/steering", name="steering chip"),
                         rrb.TimeSeriesView(origin="/signals/magnetometer", name="magnetometer counts"),
                         *(rrb.TimeSeriesView(origin=path, name=path.rstrip("/").rsplit("/", 1)[-1]) for path in series)),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder:
    """Attaches to a twin and writes ``path`` (and its trajectory table,
    :func:`trajectories_path`); call :meth:`close` at the end. ``stream``: an open stream to
    write through instead of a new one, its file now ``path``, for a caller that records twin
    after twin (twin/api.py's reset): rerun 0.41 keeps about 1.5 MB of every stream made and
    1.3 MB of every blueprint sent, so such a stream's later files carry no blueprint (the
    viewer lays them out itself)."""

    def __init__(self, twin: Twin, path: Path, recording_id: str, stream: rr.RecordingStream | None = None):
        self.twin = twin
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        rec = stream if stream is not None else rr.RecordingStream(APP_ID, recording_id=recording_id)
        rec.save(str(self.path))
        self.rec = rec
        self.trajectories = trajectories_path(self.path)
        self._table = self.trajectories.open("w", newline="")
        self._rows = csv.writer(self._table)
        self._rows.writerow(TRAJECTORY_COLUMNS)
        self._truth: list[list[float]] = []
        self._odometry: list[list[float]] = []
        self._piece = 0
        self._pose_times: list[float] = []
        self._root_poses: list[np.ndarray] = []  # the chassis in the world: x y z, quaternion x y z w
        self._joint_values: list[np.ndarray] = []
        self._signal_times: list[float] = []
        self._signal_rows: list[np.ndarray] = []
        m = twin._model
        self._chassis = m.body("chassis").id
        self._start = twin._scene.arena.start_pose
        series = [topic for topic in twin.experimenter.bus.topics if topic.series is not None]
        if stream is None:
            rec.send_blueprint(blueprint(arena_radius_m(m), tuple(topic.series for topic in series)))
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == 0 and m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE:
                _log_geom(rec, f"/world/arena/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f'geom_{g}'}",
                          m, g)
        tree = _log_robot(rec, twin)
        self._joints = tree.joints()
        self._joint_qpos = np.array([m.joint(j.name).qposadr[0] for j in self._joints])
        self._root_frame = tree.root_link().name
        # the transducers and the magnetometer are the head's sites: drawn in its link's frame
        self._sonar_frames = [_site_in_body(m, m.site(int(s)).name) for s in twin._sonar.site_ids]
        for n, (frame, _, _) in enumerate(self._sonar_frames, start=1):
            for path in (f"{HEAD}/sonar/{n}", f"{HEAD}/sonar/{n}/echo"):
                rec.log(path, rr.CoordinateFrame(frame), static=True)
        self._magnetometer = _site_in_body(m, "magnetometer")
        rec.log(f"{HEAD}/magnetometer", rr.CoordinateFrame(self._magnetometer[0]), static=True)
        for chip in ("drive", "steering"):
            for signal in SIGNALS:
                rec.log(f"/signals/{chip}/{signal}", rr.SeriesLines(colors=[SIGNAL_COLOURS[signal]], names=signal),
                        static=True)
        for sensor, colour in (("A", [200, 0, 200]), ("B", [0, 150, 150])):
            rec.log(f"/signals/magnetometer/{sensor}", rr.SeriesLines(colors=[colour], names=f"sensor {sensor}"),
                    static=True)
        now = twin.time_s
        for topic in series:
            for name in topic.fields:
                rec.log(f"{topic.series}/{name}", rr.SeriesLines(names=name), static=True)
        self._series = {topic.name: ([], [[] for _ in topic.fields]) for topic in series}  # times, each field's
        twin.log_chip_signals(SIGNAL_DECIMATION)
        self._events = [twin._scheduler.every(1.0 / POSE_RATE_HZ, self._on_pose_time, "recording.poses",
                                             phase_s=now + 1.0 / POSE_RATE_HZ, observer=True),
                        twin._scheduler.every(1.0 / PATH_RATE_HZ, lambda t: self._log_paths(), "recording.paths",
                                             phase_s=now + 1.0 / PATH_RATE_HZ, observer=True)]
        self._beams: dict[int, list[tuple]] = {}  # sensor -> (time, length, colour, radius, echo)
        self._buffered_readings = 0
        self._listening = [(twin.hardware.chip_signals, self._take_signals),
                           (twin.experimenter.readings, self._on_reading),
                           (twin.experimenter.magnetometer_counts, self._on_magnetometer)]
        self._listening += [(twin.experimenter.bus[name], self._series_listener(name)) for name in self._series]
        for channel, listener in self._listening:
            channel.subscribe(listener)
        self._log_poses()

    def _time(self) -> None:
        self.rec.set_time("sim_time", duration=self.twin.time_s)

    def _on_pose_time(self, t: float) -> None:
        self._log_poses()

    def _take_signals(self, times_s: np.ndarray, rows: np.ndarray) -> None:
        """The chips' signals (rows of twin.inner_loop.SIGNAL_ROW: command, position, motor
        command and PWM duty of each, as the chips' own compiled code gives them) from the twin's
        compiled loop, sent in columns when a batch is full."""
        self._signal_times.extend(times_s.tolist())
        self._signal_rows.append(rows)
        if len(self._signal_times) >= SIGNAL_BATCH:
            self._send_signals()

    def _send_signals(self) -> None:
        if not self._signal_times:
            return
        times = [rr.TimeColumn("sim_time", duration=self._signal_times)]
        rows = np.concatenate(self._signal_rows)
        for name in ("drive", "steering"):
            command, actual = rows[f"{name}_command"], rows[f"{name}_position"]
            values = (command, actual, command - actual, rows[f"{name}_motor_command"], rows[f"{name}_pwm_duty"] * 100)
            for signal, column in zip(SIGNALS, values):
                self.rec.send_columns(f"/signals/{name}/{signal}", indexes=times,
                                      columns=rr.Scalars.columns(scalars=column.astype(float)))
        self._signal_times, self._signal_rows = [], []

    def _log_poses(self) -> None:
        """Buffer the robot's pose (the chassis in the world and every URDF joint's value, from
        MuJoCo's state), extend the paths and write the trajectory table's row."""
        twin = self.twin
        d = twin._data
        self._pose_times.append(twin.time_s)
        self._root_poses.append(np.concatenate((d.xpos[self._chassis], d.xquat[self._chassis][[1, 2, 3, 0]])))
        self._joint_values.append(d.qpos[self._joint_qpos].copy())
        if len(self._pose_times) >= POSE_BATCH:
            self._send_poses()
        piece = int(twin.time_s // PATH_PIECE_S)
        if piece != self._piece and self._truth:  # a new piece starts where the last ended
            self._log_paths()  # the old piece, complete
            self._piece, self._truth, self._odometry = piece, self._truth[-1:], self._odometry[-1:]
        x, y = (float(v) for v in twin._truth.xy)
        self._truth.append([x, y, 0.002])
        sx, sy, syaw = self._start
        o = twin._host.odometry
        c, s = math.cos(syaw), math.sin(syaw)
        ox, oy = sx + c * o.x_m - s * o.y_m, sy + s * o.x_m + c * o.y_m
        self._odometry.append([ox, oy, 0.004])
        self._rows.writerow((repr(float(twin.time_s)), repr(x), repr(y), repr(float(twin._truth.yaw)),
                             repr(ox), repr(oy), repr(syaw + o.theta_rad)))

    def _log_paths(self) -> None:
        """The present piece of each path, as it stands (at PATH_RATE_HZ: a strip re-logged at
        every pose would cost more than the simulation)."""
        self._time()
        k = f"{self._piece:05d}"
        for name, points, colour in (("truth", self._truth, [30, 30, 30]), ("odometry", self._odometry, [0, 90, 255])):
            self.rec.log(f"/world/paths/{name}/{k}", rr.LineStrips3D(np.asarray(points, dtype=np.float32)[None],
                                                                      colors=[colour], radii=[0.004]))

    def _send_poses(self) -> None:
        """The buffered poses as columns: the chassis's frame in the world's, and each joint's
        transform (``rerun.urdf`` computes it from the joint's value and its URDF origin)."""
        if not self._pose_times:
            return
        times = [rr.TimeColumn("sim_time", duration=self._pose_times)]
        count = len(self._pose_times)
        root, values = np.stack(self._root_poses), np.stack(self._joint_values)
        self.rec.send_columns(f"{JOINTS}/root", indexes=times,
                              columns=rr.Transform3D.columns(translation=root[:, :3], quaternion=root[:, 3:],
                                                             parent_frame=[WORLD_FRAME] * count,
                                                             child_frame=[self._root_frame] * count))
        for k, joint in enumerate(self._joints):
            # MuJoCo's joint may pass its URDF limit by its constraint's softness: not clamped
            self.rec.send_columns(f"{JOINTS}/{joint.name}", indexes=times,
                                  columns=joint.compute_transform_columns(values[:, k].tolist(), clamp=False))
        self._pose_times, self._root_poses, self._joint_values = [], [], []

    def send_series(self, name: str, times_s, values) -> None:
        """A time series of the caller's (an experiment's traces) as ``/signals/<name>`` on the
        ``sim_time`` timeline, in one column."""
        self.rec.send_columns(f"/signals/{name}", indexes=[rr.TimeColumn("sim_time", duration=np.asarray(times_s, float))],
                              columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))

    def _series_listener(self, name: str):
        """The listener that buffers topic ``name``'s events (sent as columns every SERIES_BATCH)."""
        times, columns = self._series[name]

        def listen(*values) -> None:
            times.append(self.twin.time_s)
            for column, value in zip(columns, values, strict=True):
                column.append(float(value))
            if len(times) >= SERIES_BATCH:
                self._send_series(name)

        return listen

    def _send_series(self, name: str) -> None:
        """A series topic's buffered events, one scalar column per field under its entity path."""
        times, columns = self._series[name]
        if not times:
            return
        topic = self.twin.experimenter.bus[name].topic
        index = [rr.TimeColumn("sim_time", duration=np.asarray(times))]
        for field, column in zip(topic.fields, columns):
            self.rec.send_columns(f"{topic.series}/{field}", indexes=index,
                                  columns=rr.Scalars.columns(scalars=np.asarray(column, dtype=float)))
            column.clear()
        times.clear()

    def _on_reading(self, reading, accepted) -> None:
        """Buffer the reading's beam (green accepted, red rejected, grey first reading or no
        echo) and echo point; sent as columns every SONAR_BATCH readings."""
        if reading.range_m is None:
            length, colour, radius = NO_ECHO_BEAM_M, _GREY, 0.002
        else:
            length, radius = reading.range_m, 0.003
            colour = _GREY if accepted is None else (_GREEN if accepted else _RED)
        self._beams.setdefault(reading.sensor, []).append((self.twin.time_s, length, colour, radius,
                                                           reading.range_m is not None))
        self._buffered_readings += 1
        if self._buffered_readings >= SONAR_BATCH:
            self._send_readings()

    def _send_readings(self) -> None:
        """Each transducer's beams (and echo points) in its link's frame: from the transducer
        along its axis, so the beam turns with the head."""
        for sensor, beams in self._beams.items():
            times, lengths, colours, radii, echoed = (np.asarray(v) for v in zip(*beams))
            _, origin, rot = self._sonar_frames[sensor]
            ends = origin + rot[:, 2] * lengths[:, None]  # the site's z axis points outward
            strips = np.stack((np.broadcast_to(origin, ends.shape), ends), axis=1).astype(np.float32)
            colours = colours.astype(np.uint8)
            path = f"{HEAD}/sonar/{sensor + 1}"
            self.rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=times)],
                                  columns=rr.LineStrips3D.columns(strips=strips, colors=colours,
                                                                  radii=radii.astype(np.float32)))
            if echoed.any():
                self.rec.send_columns(f"{path}/echo", indexes=[rr.TimeColumn("sim_time", duration=times[echoed])],
                                      columns=rr.Points3D.columns(positions=ends[echoed].astype(np.float32),
                                                                  colors=colours[echoed],
                                                                  radii=np.full(int(echoed.sum()), 0.01, np.float32)))
        self._beams, self._buffered_readings = {}, 0

    def _on_magnetometer(self, count_a: int, count_b: int) -> None:
        """The field the head measured (the robot's own calibration of its counts), drawn from
        the magnetometer at 1 m per oersted in the head's frame, and the raw counts as time series."""
        self._time()
        ha = field_from_counts(count_a, SENSOR_A, THESIS_COEFFICIENTS["A"])
        hb = field_from_counts(count_b, SENSOR_B, THESIS_COEFFICIENTS["B"])
        _, origin, rot = self._magnetometer
        vector = rot[:, 0] * ha + rot[:, 1] * hb
        self.rec.log(f"{HEAD}/magnetometer", rr.Arrows3D(vectors=[vector.tolist()], origins=[origin.tolist()],
                                                          colors=[[200, 0, 200]]))
        self.rec.log("/signals/magnetometer/A", rr.Scalars(float(count_a)))
        self.rec.log("/signals/magnetometer/B", rr.Scalars(float(count_b)))

    def close(self, end_stream: bool = True) -> None:
        """Send what is buffered and finalise the recording and the table (each is tried; the
        errors are raised together, each naming its file); the stream stays open (for the next
        twin's :class:`Recorder`) unless ``end_stream``."""
        for event in self._events:
            Scheduler.cancel(event)
        self.twin.flush_chip_signals()
        self.twin.log_chip_signals(0)
        for channel, listener in self._listening:
            channel.unsubscribe(listener)
        self._send_signals()
        self._send_readings()
        for name in self._series:
            self._send_series(name)
        self._log_poses()
        self._send_poses()
        self._log_paths()
        errors = []
        finish_recording = self._finish_recording if end_stream else self.rec.flush
        for path, finish in ((self.trajectories, self._table.close), (self.path, finish_recording)):
            try:
                finish()
            except (OSError, RuntimeError) as error:
                errors.append(f"{path}: {error}")
        if errors:
            raise RuntimeError("; ".join(errors))

    def _finish_recording(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
