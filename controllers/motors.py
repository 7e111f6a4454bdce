"""The drive electronics and the DC drive motor (§6.4.3, eq 7.3, §7.2).

The HCTL-1100's PWM and sign outputs are ANDed into the two directions of an H-bridge run from
the 12 V battery (robot.md): full duty gives the supply across the motor (K_a = 0.12 V per motor
command count for |MC| <= 100, eq 7.3). What the bridge does in the PWM's off-time
(``DriveParams.bridge_off_state``) decides the motor's mean current at part duty:

* ``"drive"``: the terminals are driven all the time, averaging to duty x V; the current
  follows (duty V - K w) / R whatever the inductance.
* ``"coast"``: every transistor opens; the armature's inductance keeps its current flowing
  through the flyback diodes back into the supply (the terminals at -V) until it dies, then the
  motor is open. Over one PWM cycle the current rises towards (V - K w) / R while the bridge is
  on and falls towards -(V + K w) / R after; :meth:`HBridge.mean_current` gives the cycle's
  periodic mean exactly (continuous or discontinuous conduction). Without inductance this is
  duty (V - K w) / R: the back-EMF brakes the motor only while the bridge is on.

The equations are compiled (:func:`bridge_mean_current`, :func:`dc_motor_torque`,
:func:`gearbox_relief`) over the components' records (:data:`HBRIDGE_RECORD`,
:data:`DC_MOTOR_RECORD`): the twin's inner loop calls them every physics step on the records of
its :class:`HBridge` and :class:`DCMotor`, and those classes call the same functions.

The motor is a permanent-magnet DC motor with its gearbox, seen at the gearbox output shaft (the
model's ``drive_motor`` joint); its constants come from
:func:`model.drive_motor.drive_motor_constants`.

The gearbox's friction (§7.2: "static friction") is a Stribeck curve, F_c + (F_s - F_c)
exp(-(w / w_s)^2) against the output shaft's speed w. MuJoCo's friction constraint on the joint
(``frictionloss``) holds the breakaway level F_s, sticking as exactly as the solver can; once the
shaft slides, :func:`gearbox_friction_relief` gives back the part of F_s that the curve has lost
at that speed, so a sliding shaft feels the curve and a shaft at rest feels F_s.
"""

from __future__ import annotations

import math
import numpy as np

from model.checks import finite_number
from controllers.compiled import new_record, njit, record_property
from controllers.hctl1100 import PWM_PERIOD_S
from model.drive_motor import drive_motor_constants
from model.params import DriveParams, RobotParams


def _known_off_state(off_state: str) -> None:
    if off_state not in ("drive", "coast"):
        raise ValueError(f"H-bridge off-state must be 'drive' or 'coast', got {off_state!r}")


def _positive(name: str):
    def check(value) -> None:
        if not finite_number(value) or value <= 0:
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    return check


def _non_negative(name: str):
    def check(value) -> None:
        if not finite_number(value) or value < 0:
            raise ValueError(f"{name} must be a finite number, at least 0, got {value!r}")
    return check


# The H-bridge's record (read by the twin's compiled loop; HBridge is a view over it).
HBRIDGE_RECORD = np.dtype([("supply_voltage_v", np.float64), ("coasts", np.bool_), ("pwm_period_s", np.float64)])


class HBridge:
    """PWM duty (-1..1, sign from the sign pin) to the motor's terminal voltage and mean current.

    A view over :attr:`record` (:data:`HBRIDGE_RECORD`): what is set here is what the twin's
    compiled loop uses."""

    __slots__ = ("record",)

    supply_voltage_v = record_property("supply_voltage_v", float, "the battery's voltage across the bridge (V)",
                                       _positive("HBridge.supply_voltage_v"))
    pwm_period_s = record_property("pwm_period_s", float, "the chip's PWM cycle (s)", _positive("HBridge.pwm_period_s"))

    def __init__(self, supply_voltage_v: float = DriveParams.supply_voltage_v,
                 off_state: str = DriveParams.bridge_off_state, pwm_period_s: float = PWM_PERIOD_S):
        self.record = new_record(HBRIDGE_RECORD)
        self.supply_voltage_v, self.off_state, self.pwm_period_s = supply_voltage_v, off_state, pwm_period_s

    @classmethod
    def from_params(cls, params: RobotParams) -> "HBridge":
        return cls(params.drive.supply_voltage_v, params.drive.bridge_off_state)

    @property
    def off_state(self) -> str:
        """What the bridge does in the PWM's off-time: ``"drive"`` or ``"coast"`` (module docstring)."""
        return "coast" if self.record["coasts"] else "drive"

    @off_state.setter
    def off_state(self, value: str) -> None:
        _known_off_state(value)
        self.record["coasts"] = value == "coast"

    @property
    def coasts(self) -> bool:
        """Whether the bridge opens every transistor in the PWM's off-time."""
        return bool(self.record["coasts"])

    def terminal_voltage(self, duty: float) -> float:
        """The terminal voltage averaged over a PWM cycle while the bridge drives it."""
        return _finite_duty(duty) * self.supply_voltage_v

    def mean_current(self, duty: float, back_emf_v: float, resistance_ohm: float, inductance_h: float = 0.0) -> float:
        """The armature current averaged over a PWM cycle in its periodic steady state (A).

        A back-EMF above the supply (regeneration through the diodes) is left out: the drive
        never runs that fast (its top speed is the supply's).
        """
        return bridge_mean_current(self.record, _finite_duty(duty), back_emf_v, resistance_ohm, inductance_h)

    def __repr__(self) -> str:
        return (f"HBridge(supply_voltage_v={self.supply_voltage_v!r}, off_state={self.off_state!r}, "
                f"pwm_period_s={self.pwm_period_s!r})")


def _finite_duty(duty: float) -> float:
    """A duty clipped to [-1, 1]; a non-finite duty is an error, never full power."""
    duty = float(duty)
    if not math.isfinite(duty):
        raise ValueError(f"PWM duty must be a finite number in [-1, 1], got {duty}")
    return max(-1.0, min(1.0, duty))


@njit(cache=True)
def _coasting_mean_current(duty: float, back_emf_v: float, r: float, inductance_h: float, v: float,
                           period_s: float) -> float:
    """The coasting bridge's cycle-mean current for a duty in [0, 1] (module docstring)."""
    i_on, i_off = (v - back_emf_v) / r, -(v + back_emf_v) / r
    if duty == 0.0 or i_on <= 0.0 or i_off >= 0.0:
        return 0.0
    if inductance_h <= 0.0:
        return duty * i_on
    tau = inductance_h / r
    t_on = duty * period_s
    a, b = math.exp(-t_on / tau), math.exp(-(period_s - t_on) / tau)
    i_start = (i_off * (1.0 - b) + i_on * (1.0 - a) * b) / (1.0 - a * b)
    if i_start >= 0.0:  # continuous conduction: the terminals at +V, then -V, all the cycle
        return ((2.0 * duty - 1.0) * v - back_emf_v) / r
    i_peak = i_on * (1.0 - a)  # discontinuous: from zero, up while on, down to zero after
    t_decay = tau * math.log((i_peak - i_off) / -i_off)
    return ((v - back_emf_v) * t_on - (v + back_emf_v) * t_decay) / (r * period_s)


@njit(cache=True)
def bridge_mean_current(bridge, duty: float, back_emf_v: float, r: float, inductance_h: float) -> float:
    """The armature's cycle-mean current (A) for a signed duty in [-1, 1] through the bridge
    whose record is ``bridge`` (module docstring)."""
    v, period_s = bridge.supply_voltage_v, bridge.pwm_period_s
    if not bridge.coasts:
        return (duty * v - back_emf_v) / r
    if duty < 0.0:
        return -_coasting_mean_current(-duty, -back_emf_v, r, inductance_h, v, period_s)
    return _coasting_mean_current(duty, back_emf_v, r, inductance_h, v, period_s)


@njit(cache=True)
def dc_motor_torque(motor, bridge, duty: float, speed_rad_s: float, dt_s: float) -> float:
    """Shaft torque (N m) over the next ``dt_s`` of the motor whose record is ``motor`` behind
    the bridge ``bridge``; the armature current ``motor.current_a`` is advanced here (module
    docstring of :class:`DCMotor`)."""
    k, r, inductance_h = motor.back_emf_v_s_per_rad, motor.resistance_ohm, motor.inductance_h
    steady = bridge_mean_current(bridge, duty, k * speed_rad_s, r, inductance_h)
    if inductance_h <= 0.0:
        motor.current_a = steady
    else:
        motor.current_a = steady + (motor.current_a - steady) * math.exp(-dt_s * r / inductance_h)
    return k * motor.current_a


@njit(cache=True)
def gearbox_friction_relief(speed_rad_s: float, breakaway_nm: float, sliding_nm: float,
                            stribeck_speed_rad_s: float) -> float:
    """The torque (N m, along the motion) that lowers the joint's breakaway friction to the
    Stribeck curve at ``speed_rad_s`` (module docstring): zero at rest, F_s - F_c when fast."""
    if breakaway_nm <= sliding_nm or speed_rad_s == 0.0:
        return 0.0
    lost = (breakaway_nm - sliding_nm) * (1.0 - math.exp(-(speed_rad_s / stribeck_speed_rad_s) ** 2))
    return lost if speed_rad_s > 0.0 else -lost


@njit(cache=True)
def gearbox_relief(motor, speed_rad_s: float) -> float:
    """:func:`gearbox_friction_relief` of the gearbox of the motor whose record is ``motor``."""
    return gearbox_friction_relief(speed_rad_s, motor.gearbox_breakaway_nm, motor.gearbox_friction_nm,
                                   motor.gearbox_stribeck_speed_rad_s)


def gearbox_friction_nm(speed_rad_s: float, params: RobotParams) -> float:
    """The Stribeck curve's friction (N m, opposing the motion) of a shaft sliding at
    ``speed_rad_s``: what the joint's F_s less the relief leaves."""
    motor = DCMotor.from_params(params)
    return motor.gearbox_breakaway_nm - abs(motor.friction_relief(speed_rad_s))


# The DC motor's record, with its gearbox's friction (read by the twin's compiled loop).
DC_MOTOR_RECORD = np.dtype([("back_emf_v_s_per_rad", np.float64), ("resistance_ohm", np.float64),
                            ("inductance_h", np.float64), ("gearbox_breakaway_nm", np.float64),
                            ("gearbox_friction_nm", np.float64), ("gearbox_stribeck_speed_rad_s", np.float64),
                            ("current_a", np.float64)])


class DCMotor:
    """Armature circuit L di/dt = V - R i - K w, torque K i, at the gearbox output.

    The bridge gives the current's periodic mean over a PWM cycle (:meth:`HBridge.mean_current`);
    the mean follows it with the electrical time constant L / R, advanced exactly over each step
    for the speed held constant (stable at any step). With ``inductance_h`` = 0 (the thesis:
    electrical time constant negligible) the current is quasi-static. The gearbox's Stribeck
    friction (module docstring; zero breakaway: none) belongs to the motor too.

    A view over :attr:`record` (:data:`DC_MOTOR_RECORD`): what is set here is what the twin's
    compiled loop uses.
    """

    __slots__ = ("record",)

    back_emf_v_s_per_rad = record_property("back_emf_v_s_per_rad", float, "K (V s/rad = N m/A)",
                                           _positive("DCMotor.back_emf_v_s_per_rad"))
    resistance_ohm = record_property("resistance_ohm", float, "the armature's R (ohm)",
                                     _positive("DCMotor.resistance_ohm"))
    inductance_h = record_property("inductance_h", float, "the armature's L (H; 0: quasi-static)",
                                   _non_negative("DCMotor.inductance_h"))
    gearbox_breakaway_nm = record_property("gearbox_breakaway_nm", float, "the gearbox's F_s (N m)",
                                           _non_negative("DCMotor.gearbox_breakaway_nm"))
    gearbox_friction_nm = record_property("gearbox_friction_nm", float, "the gearbox's sliding F_c (N m)",
                                          _non_negative("DCMotor.gearbox_friction_nm"))
    gearbox_stribeck_speed_rad_s = record_property("gearbox_stribeck_speed_rad_s", float,
                                                   "the Stribeck curve's w_s (rad/s)",
                                                   _positive("DCMotor.gearbox_stribeck_speed_rad_s"))
    current_a = record_property("current_a", float, "the armature current (A), the motor's state")

    def __init__(self, back_emf_v_s_per_rad: float, resistance_ohm: float, inductance_h: float = 0.0,
                 gearbox_breakaway_nm: float = 0.0, gearbox_friction_nm: float = 0.0,
                 gearbox_stribeck_speed_rad_s: float = 1.0):
        self.record = new_record(DC_MOTOR_RECORD)
        self.back_emf_v_s_per_rad, self.resistance_ohm = back_emf_v_s_per_rad, resistance_ohm
        self.inductance_h, self.gearbox_breakaway_nm = inductance_h, gearbox_breakaway_nm
        self.gearbox_friction_nm, self.gearbox_stribeck_speed_rad_s = gearbox_friction_nm, gearbox_stribeck_speed_rad_s

    @classmethod
    def from_params(cls, params: RobotParams) -> "DCMotor":
        c, d = drive_motor_constants(params), params.drive
        return cls(c.back_emf_v_s_per_rad, c.armature_resistance_ohm, d.armature_inductance_h,
                   d.gearbox_breakaway_nm, d.gearbox_friction_nm, d.gearbox_stribeck_speed_rad_s)

    def torque(self, bridge: HBridge, duty: float, speed_rad_s: float, dt_s: float) -> float:
        """Shaft torque (N m) over the next ``dt_s`` with the bridge at ``duty`` and the shaft at
        ``speed_rad_s``."""
        return dc_motor_torque(self.record, bridge.record, _finite_duty(duty), float(speed_rad_s), float(dt_s))

    def friction_relief(self, speed_rad_s: float) -> float:
        """The torque that lowers the joint's breakaway friction to the gearbox's Stribeck curve
        (:func:`gearbox_friction_relief`), as the twin's loop adds it to the motor's."""
        return gearbox_relief(self.record, float(speed_rad_s))

    def __repr__(self) -> str:
        return "DCMotor(" + ", ".join(f"{n}={float(self.record[n])!r}" for n in DC_MOTOR_RECORD.names) + ")"
