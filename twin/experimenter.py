"""The experimenter's face of the twin (``twin.experimenter``): what the scoring and the lab
see and do, never the robot.

The ground truth, the arena and its floor, the lab's magnetic field, hooks at the
experimenter's own times, a run traced at every physics step with named columns, the
disturbance of §8.2 (lifting the robot elsewhere unseen by its encoders), the twin's event
bus with the topics a recording subscribes to, and a picture of the scene. The robot's software gets
``twin.robot`` (twin/robot.py) and never this; the bench's electronics are
``twin.hardware`` (twin/hardware.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterator

import mujoco
import numpy as np

from model.arenas import Arena, FloorType
from twin.events import MAGNETOMETER_COUNTS, READINGS, EventBus, Subscription
from twin.render import render_frame

if TYPE_CHECKING:
    from twin.runtime import GroundTruth, Twin


@dataclass(frozen=True)
class RunTrace:
    """Every physics step of a traced run: the time after each step, the controls and ``qpos``,
    with the columns an experimenter asks for by name.

    It unpacks as ``times_s, ctrl, qpos`` (the arrays themselves).

    Attributes
    ----------
    times_s : numpy.ndarray
        The simulated time after each step (s), shape (steps,).
    ctrl : numpy.ndarray
        The motor torques MuJoCo applied (N m), shape (steps, nu), in the model's actuator order.
    qpos : numpy.ndarray
        The joint positions after each step, shape (steps, nq).
    """

    times_s: np.ndarray
    ctrl: np.ndarray
    qpos: np.ndarray
    actuator_columns: dict[str, int]  # actuator name -> column of ``ctrl``
    root_column: int  # the free joint's first ``qpos`` column (the chassis's x)

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter((self.times_s, self.ctrl, self.qpos))

    def torque_nm(self, actuator: str) -> np.ndarray:
        """The torque (N m) on ``actuator``'s shaft at every step (a view of :attr:`ctrl`)."""
        if actuator not in self.actuator_columns:
            raise ValueError(f"unknown actuator {actuator!r}; known: {', '.join(self.actuator_columns)}")
        return self.ctrl[:, self.actuator_columns[actuator]]

    @property
    def drive_torque_nm(self) -> np.ndarray:
        """The DC motor's torque on the drive shaft at every step (N m)."""
        return self.torque_nm("drive_motor")

    @property
    def steer_torque_nm(self) -> np.ndarray:
        """The steering stepper's torque at every step (N m)."""
        return self.torque_nm("steer_motor")

    @property
    def head_torque_nm(self) -> np.ndarray:
        """The head stepper's torque at every step (N m)."""
        return self.torque_nm("head_motor")

    @property
    def x_m(self) -> np.ndarray:
        """The chassis's true x in the world at every step (m)."""
        return self.qpos[:, self.root_column]

    @property
    def y_m(self) -> np.ndarray:
        """The chassis's true y in the world at every step (m)."""
        return self.qpos[:, self.root_column + 1]


class Experimenter:
    """What the experimenter sees and does (``twin.experimenter``).

    Parameters
    ----------
    twin : Twin
        The twin whose truth this is; made by the twin itself.

    Attributes
    ----------
    truth : GroundTruth
        What really happened (pose, head angle, speed, the physics), for scoring and logging.
    bus : EventBus
        Every topic of the twin (twin/events.py): the built-in ones and those of the components
        a configuration adds (``twin.experimenter.bus["head_gyro"].subscribe(...)``).
    readings : Subscription
        Each sonar reading with EERUF's verdict: ``listener(reading, accepted)`` (the bus's
        READINGS topic).
    magnetometer_counts : Subscription
        Each magnetometer count as its 40 ms window closes: ``listener(a, b)`` (the bus's
        MAGNETOMETER_COUNTS topic).
    """

    __slots__ = ("_twin", "truth", "bus", "readings", "magnetometer_counts")

    def __init__(self, twin: "Twin", truth: "GroundTruth", bus: EventBus):
        self._twin = twin
        self.truth = truth
        self.bus = bus
        self.readings: Subscription = bus[READINGS]
        self.magnetometer_counts: Subscription = bus[MAGNETOMETER_COUNTS]

    # ------------------------------------------------------------------ the lab

    @property
    def arena(self) -> Arena:
        """The arena the robot runs in (its walls, objects, field, start pose)."""
        return self._twin._scene.arena

    @property
    def floor(self) -> FloorType:
        """The floor under the robot, with the run's tyre friction and spin coefficient."""
        return self._twin._scene.floor

    def field_at(self, x_m: float, y_m: float) -> np.ndarray:
        """The lab's true horizontal magnetic field (Oe, world x and y) at a floor position:
        the Earth's and the lab's distortion, without the head stepper's magnets."""
        return self._twin._magnetometer.lab_field(x_m, y_m)

    def stepper_field_error_deg(self, stepper_state: int) -> float:
        """How far the head stepper's magnets would turn the field direction the head's sensors
        see where the head now stands (§7.4's four-step undulation): the part of a magnetometer
        reading's error that depends on the head's step.

        Parameters
        ----------
        stepper_state : int
            The stepper's electrical state: its step count (taken modulo 4).

        Returns
        -------
        float
            The sensed field's angle less the lab field's own, in the head frame (degrees).
        """
        x, y = self.truth.xy
        return math.degrees(self._twin._magnetometer.stepper_angle_error_rad(x, y, self.truth.head_world_angle,
                                                                          stepper_state))

    # ------------------------------------------------------------------ hooks

    def every(self, period_s: float, callback: Callable[[float], None], name: str, phase_s: float = 0.0,
              observer: bool = False):
        """Call ``callback(t)`` at ``phase_s + k period_s`` (k = 0, 1, ...) of simulated time.

        Parameters
        ----------
        period_s, phase_s : float
            The hook's period and first time (s).
        callback : callable
            Called with the simulated time; an experimenter's watcher, progress bar or path.
        name : str
            What the hook is, for errors.
        observer : bool
            True for a hook that only watches: a condition ending a ``run_until`` is then never
            judged at its times (twin/scheduler.py). False, as the scheduler's own default, so
            that every experiment keeps the times its conditions have always been judged at.

        Returns
        -------
        object
            The scheduled event.
        """
        return self._twin._scheduler.every(period_s, callback, name, phase_s=phase_s, observer=observer)

    # ------------------------------------------------------------------ the hand

    def displace_robot(self, dx_m: float = 0.0, dy_m: float = 0.0, dyaw_rad: float = 0.0) -> None:
        """Lift the robot, move it by (dx, dy) and turn it by dyaw about its own vertical axis,
        and put it down at rest (§8.2's disturbances): every joint inside the robot keeps its
        angle, so no encoder sees it."""
        twin = self._twin
        root = self.truth.root_qpos_address
        dof = int(twin._model.joint("root").dofadr[0])
        q = twin._data.qpos
        q[root] += dx_m
        q[root + 1] += dy_m
        turned = np.zeros(4)
        mujoco.mju_mulQuat(turned, np.array([math.cos(dyaw_rad / 2), 0.0, 0.0, math.sin(dyaw_rad / 2)]),
                           q[root + 3:root + 7].copy())
        q[root + 3:root + 7] = turned
        twin._data.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(twin._model, twin._data)

    # ------------------------------------------------------------------ records

    def trace(self, seconds: float) -> RunTrace:
        """Run ``seconds`` of simulated time recording every physics step (the clock moves on,
        as with ``twin.run_for``)."""
        twin = self._twin
        times, ctrl, qpos = twin._run_traced(seconds)
        m = twin._model
        columns = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a): a for a in range(m.nu)}
        return RunTrace(times, ctrl, qpos, columns, self.truth.root_qpos_address)

    def render(self, width: int = 960, height: int = 720, view: str = "arena") -> np.ndarray:
        """An RGB image (height x width x 3, uint8) of the scene as it is now (twin/render.py)."""
        return render_frame(self._twin._scene, self._twin._data, width=width, height=height, view=view)
