"""Rerun recording of a twin run: optional, headless (to a .rrd file), never changing results.

Entity tree (after Rerun's examples): ``/world/arena/<geom>`` static; ``/world/robot/<body>``
moving, with its geoms beneath it; ``/world/paths/truth/<k>`` and ``/world/paths/odometry/<k>``
(the paths in pieces of PATH_PIECE_S, so that logging them costs linear, not quadratic, time);
``/world/sonar/<n>`` beams (green accepted, red rejected, grey first reading) and echo points
(sent in columns, SONAR_BATCH readings at a time);
``/world/magnetometer`` the field the head measured; ``/signals/<chip>/<signal>`` the chips'
command, position, error, motor command and PWM as time series (sent in columns, a batch at a
time). Simulated time is the ``sim_time`` timeline. It only reads the twin's state; it draws no random numbers.
Its periodic work runs as observer events of the scheduler (the compiled loop runs between them).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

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
NO_ECHO_BEAM_M = 0.3  # a reading with no echo is drawn as a grey line this long from the transducer
SIGNALS = ("command", "position", "error", "motor_command", "pwm")
_GREY, _GREEN, _RED = (160, 160, 160), (0, 180, 0), (220, 0, 0)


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


class Recorder:
    """Attaches to a twin and writes ``path``; call :meth:`close` at the end."""

    def __init__(self, twin: Twin, path: Path, recording_id: str):
        self.twin = twin
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        rec.save(str(self.path))
        self.rec = rec
        self._truth: list[list[float]] = []
        self._odometry: list[list[float]] = []
        self._piece = 0
        self._pose_times: list[float] = []
        self._pose_translations: list[np.ndarray] = []
        self._pose_quaternions: list[np.ndarray] = []
        self._signal_times: list[float] = []
        self._signal_rows: list[np.ndarray] = []
        m = twin.model
        self._bodies = np.array([b for b in range(m.nbody) if m.body_rootid[b] == m.body("chassis").id])
        start = twin.scene.arena.start_pose
        self._start = start
        rec.send_blueprint(rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="/world", name="robot and arena"),
                rrb.Vertical(rrb.TimeSeriesView(origin="/signals/drive", name="drive chip"),
                             rrb.TimeSeriesView(origin="/signals/steering", name="steering chip")),
                column_shares=[3, 2],
            ),
            collapse_panels=True,
        ))
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for g in range(m.ngeom):
            body = m.geom_bodyid[g]
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom_{g}"
            if body == 0 and m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE:
                _log_geom(rec, f"/world/arena/{name}", m, g)
            elif body in self._bodies and m.geom_group[g] == 2:
                _log_geom(rec, f"/world/robot/{m.body(body).name}/{name}", m, g)
        for chip in ("drive", "steering"):
            for signal, colour in (("command", [40, 120, 255]), ("position", [255, 140, 0]), ("error", [200, 0, 0]),
                                   ("motor_command", [0, 160, 0]), ("pwm", [120, 120, 120])):
                rec.log(f"/signals/{chip}/{signal}", rr.SeriesLines(colors=[colour], names=signal), static=True)
        now = twin.time_s
        twin.log_chip_signals(SIGNAL_DECIMATION, self._take_signals)
        self._events = [twin.scheduler.every(1.0 / POSE_RATE_HZ, self._on_pose_time, "recording.poses",
                                             phase_s=now + 1.0 / POSE_RATE_HZ, observer=True),
                        twin.scheduler.every(1.0 / PATH_RATE_HZ, lambda t: self._log_paths(), "recording.paths",
                                             phase_s=now + 1.0 / PATH_RATE_HZ, observer=True)]
        self._beams: dict[int, list[tuple]] = {}  # sensor -> (time, origin, axis, length, colour, radius, echo)
        self._sonar_sites = list(twin.sonar.site_ids)
        self._buffered_readings = 0
        twin.reading_listeners.append(self._on_reading)
        twin.magnetometer_listeners.append(self._on_magnetometer)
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
        twin = self.twin
        d = twin.data
        self._pose_times.append(twin.time_s)
        self._pose_translations.append(d.xpos[self._bodies])
        self._pose_quaternions.append(d.xquat[self._bodies][:, [1, 2, 3, 0]])  # MuJoCo's wxyz as xyzw
        if len(self._pose_times) >= POSE_BATCH:
            self._send_poses()
        piece = int(twin.time_s // PATH_PIECE_S)
        if piece != self._piece and self._truth:  # a new piece starts where the last ended
            self._log_paths()  # the old piece, complete
            self._piece, self._truth, self._odometry = piece, self._truth[-1:], self._odometry[-1:]
        x, y = twin.truth.xy
        self._truth.append([float(x), float(y), 0.002])
        sx, sy, syaw = self._start
        o = twin.host.odometry
        c, s = math.cos(syaw), math.sin(syaw)
        self._odometry.append([sx + c * o.x_m - s * o.y_m, sy + s * o.x_m + c * o.y_m, 0.004])

    def _log_paths(self) -> None:
        """The present piece of each path, as it stands (at PATH_RATE_HZ: a strip re-logged at
        every pose would cost more than the simulation)."""
        self._time()
        k = f"{self._piece:05d}"
        for name, points, colour in (("truth", self._truth, [30, 30, 30]), ("odometry", self._odometry, [0, 90, 255])):
            self.rec.log(f"/world/paths/{name}/{k}", rr.LineStrips3D(np.asarray(points, dtype=np.float32)[None],
                                                                      colors=[colour], radii=[0.004]))

    def _send_poses(self) -> None:
        if not self._pose_times:
            return
        times = [rr.TimeColumn("sim_time", duration=self._pose_times)]
        translations, quaternions = np.stack(self._pose_translations), np.stack(self._pose_quaternions)
        for k, b in enumerate(self._bodies):
            self.rec.send_columns(f"/world/robot/{self.twin.model.body(b).name}", indexes=times,
                                  columns=rr.Transform3D.columns(translation=translations[:, k],
                                                                 quaternion=quaternions[:, k]))
        self._pose_times, self._pose_translations, self._pose_quaternions = [], [], []

    def _on_reading(self, reading, accepted) -> None:
        """Buffer the reading's beam (green accepted, red rejected, grey first reading or no
        echo) and echo point; sent as columns every SONAR_BATCH readings."""
        data = self.twin.data
        site = self._sonar_sites[reading.sensor]
        if reading.range_m is None:
            length, colour, radius = NO_ECHO_BEAM_M, _GREY, 0.002
        else:
            length, radius = reading.range_m, 0.003
            colour = _GREY if accepted is None else (_GREEN if accepted else _RED)
        self._beams.setdefault(reading.sensor, []).append((self.twin.time_s, data.site_xpos[site].copy(),
                                                           data.site_xmat[site][2::3].copy(), length, colour, radius,
                                                           reading.range_m is not None))
        self._buffered_readings += 1
        if self._buffered_readings >= SONAR_BATCH:
            self._send_readings()

    def _send_readings(self) -> None:
        for sensor, beams in self._beams.items():
            times, origins, axes, lengths, colours, radii, echoed = (np.asarray(v) for v in zip(*beams))
            ends = origins + axes * lengths[:, None]
            strips = np.stack((origins, ends), axis=1).astype(np.float32)
            colours = colours.astype(np.uint8)
            path = f"/world/sonar/{sensor + 1}"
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
        the magnetometer at 1 m per oersted, and the raw counts as time series."""
        twin = self.twin
        self._time()
        ha = field_from_counts(count_a, SENSOR_A, THESIS_COEFFICIENTS["A"])
        hb = field_from_counts(count_b, SENSOR_B, THESIS_COEFFICIENTS["B"])
        site = twin.model.site("magnetometer").id
        rot = twin.data.site_xmat[site].reshape(3, 3)
        vector = rot[:, 0] * ha + rot[:, 1] * hb
        self.rec.log("/world/magnetometer", rr.Arrows3D(vectors=[vector.tolist()],
                                                         origins=[twin.data.site_xpos[site].tolist()],
                                                         colors=[[200, 0, 200]]))
        self.rec.log("/signals/magnetometer/A", rr.Scalars(float(count_a)))
        self.rec.log("/signals/magnetometer/B", rr.Scalars(float(count_b)))

    def close(self) -> None:
        for event in self._events:
            Scheduler.cancel(event)
        self.twin.flush_chip_signals()
        self.twin.log_chip_signals(0, None)
        self._send_signals()
        self._send_readings()
        self._log_poses()
        self._send_poses()
        self._log_paths()
        try:
            self.rec.flush()
            self.rec.disconnect()
        except RuntimeError as error:
            raise RuntimeError(f"{self.path}: {error}") from error
