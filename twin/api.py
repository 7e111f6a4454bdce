"""The twin from Python, in SI units (README "Python API"; examples/drive_a_square.py).

:class:`SynchroDrive` makes a twin and commands it as the robot's host did, through the
HCTL-1100s, with the conversions to the chips' registers done for you (the register API stays:
``SynchroDrive.twin.hardware.drive`` and ``.steering`` are the host's drivers, controllers/host_api.py):

>>> robot = SynchroDrive(arena="rectangle", seed=0)
>>> robot.steer(math.pi / 2)                       # the wheels to 90 degrees, waits until settled
>>> robot.drive(0.5, speed_m_s=0.2)                # half a metre in a trapezoidal profile
>>> robot.sensors().odometry_m, robot.truth().xy_m  # what the robot believes, and the truth apart

Every command goes through the chips, so it is quantised as the robot's was: a profile's
maximum speed and a velocity to whole counts per sample (4.6 cm/s), an acceleration to 1/256
count per sample squared, the wheels to a count of the
steering encoder (1/30 degree), the head to a step (0.75 degree). Each command returns the
value the chip was given, in SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from model.checks import finite_number
from model.fitted import drive_values
from model.params import DEFAULT_PARAMS, RobotParams
from model.thesis import SONAR_COUNT, linearised_field_oe
from twin.host import HEAD_STEP_RATE_STEPS_PER_S
from twin.recording import Recorder
from twin.runtime import Twin, TwinConfig
from twin.sensors.eeruf import EERUFParams

STEER_SETTLED_S = 0.2  # CHOSEN: the steering has settled once the chip holds its position this long
# CHOSEN: ... within this many counts of its command: under half the stepper's half step (15
# counts, half a degree of the wheels), which is all a half-stepping chip can resolve; a stepper
# holds the detent nearest its command deflected by its load, and the tyres' patches keep the
# twist a turn leaves in them until the robot rolls (3-5 counts on tile and carpet).
STEER_SETTLED_COUNTS = 7
HEAD_RATE_STEPS_PER_S = HEAD_STEP_RATE_STEPS_PER_S  # the host's head-stepping rate (twin/host.py)
PROFILE_TIMEOUT_S = 120.0  # CHOSEN: a profile still running after this is reported, not waited for


def load_params(path: str | Path) -> RobotParams:
    """The parameter set with a fitted-values file's drive values (`twin calibrate --write FILE`,
    or ``--from-logs DIR --write FILE``): ``SynchroDrive(params=load_params(FILE))``."""
    return DEFAULT_PARAMS.with_changes(drive={k.split(".", 1)[1]: v for k, v in drive_values(Path(path)).items()})


def wheel_counts(twin: Twin, wheel_deg: float) -> int:
    """The steering chip's position for the wheels at ``wheel_deg`` on the chassis, within +/-180."""
    return round(((wheel_deg + 180.0) % 360.0 - 180.0) * twin.params.steering.counts_per_wheel_degree)


def steer_to(twin: Twin, wheel_deg: float, timeout_s: float = 4.0) -> bool:
    """Turn the wheels to ``wheel_deg`` (the shorter way) and run until the steering chip has held
    its position (within STEER_SETTLED_COUNTS) for STEER_SETTLED_S, judged at every chip sample.
    True when it settled within ``timeout_s``."""
    twin._steering.move_to(wheel_counts(twin, wheel_deg))
    return wait_for_steering(twin, timeout_s)


def wait_for_steering(twin: Twin, timeout_s: float) -> bool:
    """Run until the steering chip has held its command (within STEER_SETTLED_COUNTS) for
    STEER_SETTLED_S, judged at every chip sample; True when it settled within ``timeout_s``."""
    chip = twin._steer_chip
    since: list[float | None] = [None]

    def settled() -> bool:
        if abs(chip.command - chip.actual_position) > STEER_SETTLED_COUNTS:
            since[0] = None
            return False
        if since[0] is None:
            since[0] = twin.time_s
        return twin.time_s - since[0] >= STEER_SETTLED_S

    return twin.run_until(settled, timeout_s, poll_s=twin.chip_period_s)


@dataclass(frozen=True)
class Sensors:
    """What the robot's computer has now. Ranges of the last sensing round (m; NaN: no echo) with
    EERUF's verdicts, the odometric pose (m, m, rad) and the wheels' and head's angles on the
    chassis (rad), the collision register (bit k: bumper k + 1), the round's time (s)."""

    ranges_m: np.ndarray  # shape (SONAR_COUNT,) = (8,)
    valid: np.ndarray  # shape (SONAR_COUNT,), bool
    round_time_s: float | None
    odometry_m: tuple[float, float]
    odometry_theta_rad: float
    wheel_angle_rad: float
    head_angle_rad: float
    collision_bits: int


@dataclass(frozen=True)
class Truth:
    """Ground truth, which the robot never sees: position in the arena (m), yaw (rad), speed (m/s)."""

    xy_m: tuple[float, float]
    yaw_rad: float
    speed_m_s: float


def _number(name: str, value, positive: bool = False) -> float:
    if not finite_number(value) or (positive and value <= 0):
        raise ValueError(f"{name} must be a {'positive ' if positive else ''}finite number, got {value!r}")
    return float(value)


class SynchroDrive:
    """The robot in an arena, driven in SI units.

    Parameters
    ----------
    arena, floor : str
        ``twin list``'s arenas (open, rectangle, rectangle-circle, objects) and floors (smooth, tile, carpet).
    seed : int
        The sensors' noise; the same seed gives the same numbers.
    params : RobotParams, optional
        The parameter set (``DEFAULT_PARAMS.with_changes(drive={...})`` for overrides, or
        :func:`load_params` of a fitted file).
    start_pose : (float, float, float), optional
        x (m), y (m), yaw (rad) in the arena; default the arena's start.
    sonar_period_s : float or None
        EERUF's period (s), at least 0.05; the sonar fires from the start unless None.
    sonar_mode : {"long", "short"}
    record : path, optional
        A Rerun recording (``.rrd``) of the run; :meth:`close` finalises it. Each :meth:`reset`
        starts a new file beside it, named by the count of resets (``run.rrd``, then
        ``run.reset-1.rrd``, ``run.reset-2.rrd``, ...), so no episode overwrites another; all
        go through one Rerun stream (one recording id), which costs no memory per reset.

    After :meth:`close` (or the end of a ``with`` block) every call but :meth:`reset` is an
    error; :meth:`reset` starts afresh.
    """

    def __init__(self, arena: str = "open", floor: str = "tile", seed: int = 0, params: RobotParams = DEFAULT_PARAMS,
                 start_pose: tuple[float, float, float] | None = None, sonar_period_s: float | None = 0.2,
                 sonar_mode: str = "long", record: str | Path | None = None):
        eeruf = EERUFParams(mode=sonar_mode) if sonar_period_s is None else \
            EERUFParams(period_s=sonar_period_s, mode=sonar_mode)  # its checks, before any twin is made
        self._settings = dict(arena=arena, floor=floor, params=params, start_pose=start_pose, eeruf=eeruf,
                              sonar=sonar_period_s is not None, record=None if record is None else Path(record))
        self._twin: Twin | None = None
        self.seed = seed
        self._recorder: Recorder | None = None
        self._stream = None  # the Rerun stream every episode's file goes through
        self._resets = 0
        self.reset()

    # ------------------------------------------------------------------ life

    def reset(self, seed: int | None = None) -> None:
        """A fresh twin at the start, the same settings (and a new seed if given); with
        ``record``, a new file (the class's docstring)."""
        self._end_episode(end_stream=False)
        s = self._settings
        self.seed = self.seed if seed is None else seed
        self._twin = Twin(TwinConfig(arena=s["arena"], floor=s["floor"], seed=self.seed, start_pose=s["start_pose"],
                                     eeruf=s["eeruf"]), s["params"])
        if s["record"] is not None:
            path = s["record"] if self._resets == 0 else \
                s["record"].with_name(f"{s['record'].stem}.reset-{self._resets}{s['record'].suffix}")
            self._recorder = Recorder(self._twin, path, recording_id=f"synchro-drive-seed{self.seed}",
                                      stream=self._stream)
            self._stream = self._recorder.rec
        self._resets += 1
        if s["sonar"]:
            self._twin.hardware.sensing.start(None)
        self._head_target = self._twin._head_driver.step_index

    def _end_episode(self, end_stream: bool) -> None:
        recorder, self._recorder = self._recorder, None
        self._twin = None
        if recorder is not None:
            if end_stream:
                self._stream = None
            recorder.close(end_stream=end_stream)

    def close(self) -> None:
        """Finalise the recording, if any, and release the twin: the robot stops here."""
        self._end_episode(end_stream=True)

    @property
    def twin(self) -> Twin:
        """The twin this drive commands (its register API: ``.drive``, ``.steering``)."""
        if self._twin is None:
            raise RuntimeError("this SynchroDrive is closed (close() or the end of its with block); "
                               "reset() starts it afresh")
        return self._twin

    @property
    def time_s(self) -> float:
        return self.twin.time_s

    @property
    def robot(self):
        """The robot's interface (twin/robot.py), for the robot's own software."""
        return self.twin.robot

    def run(self, seconds: float) -> None:
        """Simulate ``seconds`` (the physics, the chips and the sensors at full fidelity)."""
        self.twin.run_for(_number("seconds", seconds))

    # ------------------------------------------------------------------ commands

    def _counts_per_m(self) -> float:
        return self.twin.params.odometry.counts_per_m

    def drive(self, distance_m: float, speed_m_s: float = 0.2, acceleration_m_s2: float = 0.35,
              wait: bool = True) -> tuple[float, float]:
        """Drive ``distance_m`` (signed, along the wheels) in a trapezoidal profile from where the
        drive chip's command stands. Returns the (speed m/s, acceleration m/s^2) the chip was
        given; with ``wait`` runs until the profile ends (at most PROFILE_TIMEOUT_S)."""
        distance_m = _number("distance_m", distance_m)
        t, e = self.twin.chip_period_s, self._counts_per_m()
        velocity_reg = min(127, max(1, self.robot.constants.velocity_register(_number("speed_m_s", speed_m_s, True))))
        acceleration_reg = min(0x7FFF, max(1, round(_number("acceleration_m_s2", acceleration_m_s2, True) * e * t * t * 256)))
        chip = self.twin._drive
        chip.trapezoidal_move(chip.read_command_position() + round(distance_m * e), acceleration_reg, velocity_reg)
        if wait:
            self.twin.run_until(lambda: not chip.read_status().profile_running, PROFILE_TIMEOUT_S,
                                poll_s=self.twin.chip_period_s)
        return velocity_reg / (e * t), acceleration_reg / (256 * e * t * t)

    def set_speed(self, speed_m_s: float, acceleration_m_s2: float = 0.35) -> float:
        """Drive at ``speed_m_s`` (signed) along the wheels, reached at ``acceleration_m_s2``: the
        chip's Integral Velocity mode (whole counts per sample, 4.6 cm/s; the mode the robot's
        behaviours drove in, which holds the speed without error). Returns the speed the chip
        was given (m/s)."""
        t, e = self.twin.chip_period_s, self._counts_per_m()
        velocity_reg = max(-128, min(127, self.robot.constants.velocity_register(_number("speed_m_s", speed_m_s))))
        acceleration_reg = min(0x7FFF, max(1, round(_number("acceleration_m_s2", acceleration_m_s2, True)
                                                    * e * t * t * 256)))
        self.twin._drive.set_integral_velocity(velocity_reg, acceleration_reg)
        return velocity_reg / (e * t)

    def stop(self) -> None:
        """Hold where the robot is (Position Control at the present position)."""
        chip = self.twin._drive
        chip.leave_velocity_modes()
        chip.move_to(chip.read_position())

    def steer(self, wheel_angle_rad: float, wait: bool = True, timeout_s: float = 4.0) -> float:
        """Turn the wheels to ``wheel_angle_rad`` on the chassis (the shorter way). With ``wait``
        runs until the steering has settled. Returns the angle the chip was given (rad)."""
        degrees = math.degrees(_number("wheel_angle_rad", wheel_angle_rad))
        per_degree = self.twin.params.steering.counts_per_wheel_degree
        if wait:
            steer_to(self.twin, degrees, _number("timeout_s", timeout_s, True))
        else:
            self.twin._steering.move_to(wheel_counts(self.twin, degrees))
        return math.radians(self.twin._steer_chip.command / per_degree)

    def turn_head(self, head_angle_rad: float, wait: bool = True) -> float:
        """Step the head to ``head_angle_rad`` on the chassis (within its 315 degrees). Returns the
        angle it is stepped to (rad)."""
        step = math.radians(self.twin.params.head_degrees_per_step())
        limit = int(math.radians(self.twin.params.head.range_deg) / 2 / step)
        target = max(-limit, min(limit, round(_number("head_angle_rad", head_angle_rad) / step)))
        steps = target - self._head_target  # relative to the steps already queued, not to those made
        if steps:
            self.twin.step_head(steps, HEAD_RATE_STEPS_PER_S)
            self._head_target = target
        if wait:
            self.twin.run_until(lambda: self.twin._head_driver.step_index == target, 10.0, poll_s=0.01)
        return target * step

    # ------------------------------------------------------------------ sensing

    def sensors(self) -> Sensors:
        """The robot's own information now (see :class:`Sensors`)."""
        host = self.twin._host
        last = host.rounds[-1] if host.rounds else None
        ranges = np.full(SONAR_COUNT, np.nan)
        valid = np.zeros(SONAR_COUNT, dtype=bool)
        if last is not None:
            ranges = np.array([np.nan if r is None else r for r in last.ranges_m], dtype=float)
            valid = np.array(last.valid, dtype=bool)
        o = host.odometry
        return Sensors(ranges, valid, None if last is None else last.time_s, (o.x_m, o.y_m), o.theta_rad,
                       host.wheel_angle(), host.head_angle(), host.collision_bits)

    def read_magnetometer(self) -> tuple[float, float]:
        """Count for 40 ms (§6.4.7) and return the field along the head's two axes (Oe), by the
        robot's own calibration (§7.4)."""
        got: list[tuple[int, int]] = []
        self.twin.hardware.read_magnetometer(lambda a, b: got.append((a, b)))
        self.twin.run_until(lambda: bool(got), 1.0, poll_s=0.005)
        a, b = got[0]
        return linearised_field_oe(a, "A"), linearised_field_oe(b, "B")

    def truth(self) -> Truth:
        """Ground truth (never the robot's): see :class:`Truth`."""
        x, y = (float(v) for v in self.twin._truth.xy)
        return Truth((x, y), float(self.twin._truth.yaw), float(self.twin._truth.speed))

    def __enter__(self) -> "SynchroDrive":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
