"""The twin: physics, the two chips, the motors, the sensors and the host on one clock.

Every physics step (1.024 ms) the motor models turn the chips' outputs into torques on the
model's motor shafts; the chips sample every second step (2.048 ms); the sonar fires at its
EERUF times; the magnetometer counts over its 40 ms window; the host's odometry interrupt and
behaviour loop run when they are due. The per-step work runs in the compiled inner loop
(twin/inner_loop.py), which returns to Python only when something is due there. Ground truth
(``twin.experimenter.truth``) is kept apart from the host's information. A MuJoCo warning or a
non-finite state stops the run with :class:`TwinNumericalError` naming the time and the cause.

A twin is assembled from the components ``TwinConfig.components`` names (twin/components.py:
the built-in parts of twin/parts.py, then the configuration's ``extra_components``), which publish
on the twin's event bus (twin/events.py); the twin hands the compiled loop the built-in parts'
records.

Above the runtime a twin is used through its three faces: ``twin.robot`` (the robot's own
computer, twin/robot.py), ``twin.hardware`` (the bench's electronics, twin/hardware.py) and
``twin.experimenter`` (the truth, the lab and the experimenter's hand, twin/experimenter.py),
besides its clock (``run_for``, ``run_until``, ``time_s``, ``chip_period_s``), ``params`` and
``config``. The components are private (tests/test_faces.py walks the layers above).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np

from model.checks import finite_number, whole_number
from model.arenas import FloorType, get_arena, get_floor, with_tile_spin
from model.params import DEFAULT_PARAMS, RobotParams
from model.scene import Scene, chassis_yaw, load_scene
from controllers.compiled import new_record, record_array
from twin import inner_loop as loop
from twin.components import Assembly, Component, ComponentFactory
from twin.events import CHIP_SIGNALS, MAGNETOMETER_COUNTS, EventBus
from twin.experimenter import Experimenter
from twin.hardware import Hardware, Head, Sensing
from twin.host import HEAD_STEP_RATE_STEPS_PER_S
from twin.mujoco_c import mj_views
from twin.parts import BUILT_IN
from twin.robot import RobotConstants, RobotInterface
from twin.scheduler import Scheduler
from twin.sensors.eeruf import EERUFParams
from twin.sensors.magnetometer import MagnetometerParams
from twin.sensors.sonar import SonarParams

CHIP_PERIOD_S = DEFAULT_PARAMS.controller.chip_period_s  # 2.048 ms (§7.2), the default parameter set's


def chip_sample_steps(timestep_s: float, chip_period_s: float = CHIP_PERIOD_S) -> int:
    """Physics steps per chip sample: the timestep must divide the chips' period (2.048 ms)."""
    steps = round(chip_period_s / timestep_s)
    if steps < 1 or abs(steps * timestep_s - chip_period_s) > 1e-12:
        raise ValueError(f"the physics timestep {timestep_s} s does not divide the chips' sample period "
                         f"{chip_period_s} s")
    return steps


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warnings, one line on stderr (its default also writes MUJOCO_LOG.TXT into the
    working folder); the twin itself stops on them through the warning counters."""
    print(f"MuJoCo: {message.strip()}", file=sys.stderr)


mujoco.set_mju_user_warning(_mujoco_warning)


class TwinNumericalError(RuntimeError):
    """The physics went wrong: the message names the simulated time and the cause."""


@dataclass(frozen=True)
class TwinConfig:
    arena: str = "open"
    floor: str = "tile"
    start_pose: tuple[float, float, float] | None = None  # x, y, yaw in the arena (default: the arena's)
    # The sensors' noise seed. None (the default): the run's, which an experiment's context
    # (experiments/context.py ExperimentContext.configure) puts in; a twin made directly takes 0.
    seed: int | None = None
    drive_case: str = "2"  # §7.2: case 2 for Position Control
    align_steering: bool = False  # run the chip's 8.4 s Align (True) or start aligned at home
    eeruf: EERUFParams = field(default_factory=EERUFParams)
    sonar: SonarParams = field(default_factory=SonarParams)
    magnetometer: MagnetometerParams = field(default_factory=MagnetometerParams)
    # The tyres' sliding friction on the floor (None: the floor type's own, model/arenas.py): an
    # unknown of the drift (issue 15), swept by `twin reproduce --full`; the floor's spin and
    # rolling resistance stay its own.
    tyre_friction: float | None = None
    # The tile's spin coefficient (m; None: the fitted one, model/fitted.json), the carpet's
    # following it (model/arenas.with_tile_spin): a sample of the fit's interval (twin bands).
    tile_spin_m: float | None = None
    # Whether the host keeps its last KEPT_ROUNDS sensing rounds (twin/host.py): a long mapping
    # run that reads its rounds through a subscription switches the memory off.
    keep_rounds: bool = True
    # The user's components (twin/components.py), bound after the built-in ones in this order:
    # factories called once per twin (a Component class, a functools.partial of one), e.g. a
    # sensor that publishes on the bus and is recorded, without editing Twin.
    extra_components: tuple[ComponentFactory, ...] = ()

    def __post_init__(self) -> None:
        for name in ("tyre_friction", "tile_spin_m"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number (or None), got {value!r}")
        extra = self.extra_components
        if not isinstance(extra, tuple) or not all(callable(factory) for factory in extra):
            raise ValueError(f"extra_components must be a tuple of component factories (Component classes or "
                             f"functools.partial of them), got {extra!r}")

    @property
    def components(self) -> tuple[ComponentFactory, ...]:
        """Every component a twin of this configuration is built from, in order: the robot's
        built-in parts (twin/parts.py), then :attr:`extra_components`."""
        return BUILT_IN + self.extra_components


def floor_of(config: TwinConfig) -> FloorType:
    """The floor the configuration asks for, with its tyre friction and the tile's spin
    coefficient if they are given."""
    floor = get_floor(config.floor)
    if config.tile_spin_m is not None:
        floor = with_tile_spin(floor, float(config.tile_spin_m))
    if config.tyre_friction is None:
        return floor
    return dataclasses.replace(floor, friction=(float(config.tyre_friction), *floor.friction[1:]))


def _checked_start(pose, arena) -> tuple[float, float, float]:
    """A start pose (x, y, yaw) of finite numbers with (x, y) inside the arena's extent."""
    try:
        x, y, yaw = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise ValueError(f"start_pose must be three numbers (x, y, yaw), got {pose!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise ValueError(f"start_pose must be finite numbers, got {pose!r}")
    half_x, half_y = arena.extent_m[0] / 2, arena.extent_m[1] / 2
    if abs(x) > half_x or abs(y) > half_y:
        raise ValueError(f"start_pose ({x}, {y}) is outside the arena {arena.name!r} "
                         f"(x within +/-{half_x:g} m, y within +/-{half_y:g} m)")
    return x, y, yaw


class GroundTruth:
    """What really happened, for scoring and logging only; the host never reads it
    (``twin.experimenter.truth``)."""

    def __init__(self, twin: "Twin"):
        self._twin = twin
        m = twin._model
        self.root_qpos_address = int(m.joint("root").qposadr[0])
        self._head = int(m.joint("head").qposadr[0])

    @property
    def xy(self) -> np.ndarray:
        root = self.root_qpos_address
        return self._twin._data.qpos[root:root + 2].copy()

    @property
    def yaw(self) -> float:
        return chassis_yaw(self._twin._data, self._twin._model, self.root_qpos_address)

    @property
    def head_world_angle(self) -> float:
        return self.yaw + float(self._twin._data.qpos[self._head])

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self._twin._data.qvel[0:2]))

    @property
    def patch_torque_nm(self) -> np.ndarray:
        """The tyres' contact patches' torques about the vertical (N m, one per patched tyre)."""
        return self._twin._tyre_patches.torque_nm

    @property
    def model(self) -> mujoco.MjModel:
        """The physics' model, for measurements the readings above do not name (a joint's
        address, a geom's id); read it, never change it."""
        return self._twin._model

    @property
    def data(self) -> mujoco.MjData:
        """The physics' state now (joint angles, body frames, contacts), for measurements the
        readings above do not name; read it, never change it (``displace_robot`` moves the
        robot)."""
        return self._twin._data


class Twin:
    def __init__(self, config: TwinConfig = TwinConfig(), params: RobotParams = DEFAULT_PARAMS,
                 scene: Scene | None = None):
        if config.seed is None:
            config = dataclasses.replace(config, seed=0)
        if not whole_number(config.seed) or config.seed < 0:
            raise ValueError(f"the seed must be a whole number, at least 0, got {config.seed!r}")
        self.config = config
        self.params = params
        if scene is None:
            arena = get_arena(config.arena)
            if config.start_pose is not None:
                arena = dataclasses.replace(arena, start_pose=_checked_start(config.start_pose, arena))
            scene = load_scene(arena, floor_of(config), params, visuals=False)  # rendering adds them back
        self._scene = scene
        self._model = self._scene.model
        self._data = self._scene.make_data()
        self._scheduler = Scheduler(self._model.opt.timestep)
        self.chip_period_s = params.controller.chip_period_s
        self.chip_sample_steps = chip_sample_steps(self._model.opt.timestep, self.chip_period_s)
        self._bus = EventBus()
        for topic in (MAGNETOMETER_COUNTS, CHIP_SIGNALS):  # the twin's own: its window, its loop's log
            self._bus.declare(topic)
        assembly = Assembly(self._scene, self._data, params, config, self._scheduler, self._bus)
        for factory in config.components:
            assembly.add(factory)
        self._components: dict[str, Component] = assembly.components
        (self._drive_chip, self._steer_chip, self._drive, self._steering, self._dc_motor, self._bridge,
         self._steer_stepper, self._head_stepper, self._head_driver, self._encoders, self._tyre_patches,
         self._bumpers, self._magnetometer, self._sonar, self._host, self._eeruf) = (assembly[name] for name in (
            "drive_chip", "steer_chip", "drive", "steering", "dc_motor", "bridge", "steer_stepper", "head_stepper",
            "head_driver", "encoders", "tyre_patches", "bumpers", "magnetometer", "sonar", "host", "eeruf"))
        self._truth = GroundTruth(self)
        self.experimenter = Experimenter(self, self._truth, self._bus)
        self.robot = RobotInterface(self._host, lambda: self.time_s, self.step_head, self._read_magnetometer,
                                    RobotConstants.from_params(params, config.eeruf.mode))
        self.hardware = Hardware(self, self._drive, self._steering, Sensing(self._eeruf, self._bus),
                                 Head(self._head_driver, lambda: self._encoders.head_at_limit(self._data)),
                                 self._bus)

        m = self._model
        self._a_drive, self._a_steer, self._a_head = (m.actuator(n).id for n in ("drive_motor", "steer_motor", "head_motor"))
        self._warnings = self._data.warning
        self._setup_inner_loop()

    def _setup_inner_loop(self) -> None:
        """The compiled loop's own record and the components' records it reads (module
        inner_loop; each named tuple's fields are the parts' names): the components' Python
        objects are views over the same records, so a
        parameter set on ``_dc_motor``, ``_bridge``, either stepper, the bumpers or the
        encoders is what the loop uses from its next step."""
        m = self._model
        r = self._loop = new_record(loop.LOOP_RECORD)
        self._loop_array = record_array(r)
        r["timestep_s"], r["chip_sample_steps"] = m.opt.timestep, self.chip_sample_steps
        for motor, joint in (("drive", "drive_motor"), ("steer", "steer_motor"), ("head", "head_motor")):
            if motor != "drive":
                r[f"{motor}_angle_address"] = int(m.joint(joint).qposadr[0])
            r[f"{motor}_speed_address"] = int(m.joint(joint).dofadr[0])
        r["drive_actuator"], r["steer_actuator"], r["head_actuator"] = self._a_drive, self._a_steer, self._a_head
        for stepper in (self._steer_stepper, self._head_stepper):
            stepper.decay(m.opt.timestep)
        self._signal_log = np.zeros(256, dtype=loop.SIGNAL_ROW)
        self._views = mj_views(m, self._data)
        records = {name: component.record for name, component in self._components.items()}
        self._drives = loop.Drives(*(record_array(records[name]) for name in loop.Drives._fields))
        self._sensors = loop.Sensors(*(record_array(records[name]) for name in loop.Sensors._fields))
        self._patches = record_array(records["tyre_patches"])
        self._no_trace = loop.Trace(np.zeros((0, m.nu)), np.zeros((0, m.nq)), self._signal_log)

    # ------------------------------------------------------------------ clock

    @property
    def time_s(self) -> float:
        return self._scheduler.time_s

    def _advance(self, stop_step: int, done: Callable[[], bool] | None = None,
                 trace: tuple[np.ndarray, np.ndarray] | None = None) -> bool:
        """Run the compiled loop up to ``stop_step``, handling in Python what it hands back;
        with ``done``, stop as soon as ``done()`` holds after Python has run (return True)."""
        r, scheduler, host = self._loop, self._scheduler, self._host
        traced = self._no_trace if trace is None else loop.Trace(*trace, self._signal_log)
        r["trace_row"], r["stop_step"] = 0, stop_step
        eeruf, odometry = self._eeruf, host.odometry
        while True:
            r["step"], r["event_step"] = scheduler.steps, scheduler.next_due_step(loop.NEVER)
            r["head_phases"] = self._head_driver.phases
            odometry.record["head_angle_now_rad"] = host.head_angle()
            firing, sonar, store = eeruf.kernel_arguments()
            reason = loop.advance(self._views, self._loop_array, self._drives, self._sensors, self._patches,
                                  firing, sonar, store, traced)
            scheduler.steps = int(r["step"])
            eeruf.take_fired()
            if reason == loop.DONE:
                return False
            acted = True
            if reason == loop.WARNING:
                self._check()
            elif reason == loop.HOST:
                new_bumps = int(r["new_bumps"])
                if new_bumps:
                    host.handle_new_bumps(new_bumps)
                if r["signal_rows"] >= len(self._signal_log):
                    self.flush_chip_signals()
                acted = bool(new_bumps)
            else:
                acted = scheduler.run_due()
            if done is not None and acted and done():  # never judged at an observer's times
                return True

    def log_chip_signals(self, every_samples: int) -> None:
        """Have the compiled loop note both chips' command, position (the signed counter), motor
        command and PWM duty every ``every_samples`` chip samples (0: stop); they are published
        on the bus's CHIP_SIGNALS topic (``twin.hardware.chip_signals``: the times (s) and rows of
        :data:`twin.inner_loop.SIGNAL_ROW`) when the log fills and at :meth:`flush_chip_signals`."""
        self._loop["signal_every"], self._loop["signal_count"] = every_samples, 0

    def flush_chip_signals(self) -> None:
        """Publish the signals noted since the last publication."""
        rows = int(self._loop["signal_rows"])
        channel = self._bus[CHIP_SIGNALS]
        if rows and len(channel):
            log = self._signal_log[:rows].copy()
            channel.publish(log["step"] * self._model.opt.timestep, log)
        self._loop["signal_rows"] = 0

    def step(self) -> None:
        """One physics step (with the chips' sample and the events due at its start)."""
        self._advance(self._scheduler.steps + 1)

    def _check(self) -> None:
        counts = self._warnings.number
        if counts.any():
            i = int(np.nonzero(counts)[0][0])
            raise TwinNumericalError(f"MuJoCo warning {mujoco.mjtWarning(i).name} at t = {self.time_s:.4f} s "
                                     f"(index {self._warnings[i].lastinfo})")
        # MuJoCo's own checks (mj_checkPos/Vel/Acc) raise BADQPOS/BADQVEL/BADQACC warnings on a
        # non-finite or huge state, so the warning counters cover it.

    def _steps_in(self, seconds: float, what: str) -> int:
        if not finite_number(seconds) or seconds < 0:
            raise ValueError(f"{what} must be a finite, non-negative number of seconds, got {seconds!r}")
        return int(round(seconds / self._model.opt.timestep))

    def run_for(self, seconds: float, progress: Callable[[float], None] | None = None) -> None:
        """Run ``seconds`` of simulated time; ``progress(t)`` about a hundred times on the way."""
        steps = self._steps_in(seconds, "run_for's seconds")
        end = self._scheduler.steps + steps
        if progress is None:
            self._advance(end)
            return
        report = max(1, steps // 100)
        while self._scheduler.steps < end:
            self._advance(min(end, self._scheduler.steps + report))
            progress(self.time_s)

    def run_until(self, done: Callable[[], bool], timeout_s: float, poll_s: float | None = None) -> bool:
        """Run until ``done()`` or ``timeout_s`` of simulated time; return whether done.

        ``done()`` is asked whenever Python has run (a scheduler event, a bump; not a recorder's
        event, so that recording never changes a run) and, with ``poll_s``, at least every
        ``poll_s`` seconds: a condition on what the compiled loop alone changes (a profile's end,
        the odometry) needs ``poll_s`` (the chips' period, say)."""
        end = self._scheduler.steps + self._steps_in(timeout_s, "run_until's timeout")
        if done():
            return True
        if poll_s is not None:
            if not finite_number(poll_s) or poll_s <= 0:
                raise ValueError(f"run_until's poll_s must be a positive number of seconds, got {poll_s!r}")
            poll = self._scheduler.every(poll_s, lambda t: None, "run_until.poll", phase_s=self.time_s + poll_s)
        try:
            return self._advance(end, done) or done()
        finally:
            if poll_s is not None:
                Scheduler.cancel(poll)

    def _run_traced(self, seconds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Run ``seconds`` recording every physics step: the times after each step (s), the
        controls (the motor torques, steps x nu) and ``qpos`` (steps x nq); the experimenter's
        ``trace`` names their columns."""
        steps = self._steps_in(seconds, "trace's seconds")
        t0 = self._scheduler.steps
        ctrl, qpos = np.zeros((steps, self._model.nu)), np.zeros((steps, self._model.nq))
        self._advance(t0 + steps, trace=(ctrl, qpos))
        return (t0 + np.arange(1, steps + 1)) * self._model.opt.timestep, ctrl, qpos

    # ------------------------------------------------------------------ head

    def step_head(self, steps: int, rate_steps_per_s: float = HEAD_STEP_RATE_STEPS_PER_S) -> None:
        """Queue ``steps`` full head steps (signed) at a rate, as the host's stepping routine."""
        if not whole_number(steps):
            raise ValueError(f"step_head takes a whole number of steps, got {steps!r}")
        if not (isinstance(rate_steps_per_s, (int, float)) and math.isfinite(rate_steps_per_s)
                and rate_steps_per_s > 0):
            raise ValueError(f"step_head's rate must be a positive number of steps per second, got {rate_steps_per_s!r}")
        direction = 1 if steps > 0 else -1
        for k in range(abs(steps)):
            self._scheduler.after((k + 1) / rate_steps_per_s, lambda t: self._head_driver.step(direction), "head.step")

    # ------------------------------------------------------------- magnetometer

    def _read_magnetometer(self, on_counts: Callable[[int, int], None]) -> None:
        """Start the 0.04 s counting window; ``on_counts(A, B)`` when it ends (§6.4.7): the
        robot's ``read_magnetometer`` and the bench's."""
        window = self.config.magnetometer.window_s
        start_field = self._field_at_sensors()

        def finish(t: float) -> None:
            field_mid = 0.5 * (start_field + self._field_at_sensors())
            counts = self._magnetometer.counts(field_mid)
            self._bus[MAGNETOMETER_COUNTS].publish(*counts)
            on_counts(*counts)

        self._scheduler.after(window, finish, "magnetometer.window")

    def _field_at_sensors(self) -> np.ndarray:
        x, y = self._truth.xy
        return self._magnetometer.field_in_head(x, y, self._truth.head_world_angle, self._head_driver.step_index)
