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

The equations are compiled (:func:`bridge_mean_current`, :func:`dc_motor_torque`): the twin's
inner loop calls them every physics step, and the classes below call the same functions.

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
from dataclasses import dataclass, field

import numpy as np

from controllers.compiled import njit
from controllers.hctl1100 import PWM_PERIOD_S
from model.drive_motor import drive_motor_constants
from model.params import DriveParams, RobotParams


@dataclass
class HBridge:
    """PWM duty (-1..1, sign from the sign pin) to the motor's terminal voltage and mean current."""

    supply_voltage_v: float = 12.0
    off_state: str = DriveParams.bridge_off_state  # one default: the parameter set's
    pwm_period_s: float = PWM_PERIOD_S

    @classmethod
    def from_params(cls, params: RobotParams) -> "HBridge":
        return cls(params.drive.supply_voltage_v, params.drive.bridge_off_state)

    def terminal_voltage(self, duty: float) -> float:
        """The terminal voltage averaged over a PWM cycle while the bridge drives it."""
        return _finite_duty(duty) * self.supply_voltage_v

    def mean_current(self, duty: float, back_emf_v: float, resistance_ohm: float, inductance_h: float = 0.0) -> float:
        """The armature current averaged over a PWM cycle in its periodic steady state (A).

        A back-EMF above the supply (regeneration through the diodes) is left out: the drive
        never runs that fast (its top speed is the supply's).
        """
        return bridge_mean_current(_finite_duty(duty), back_emf_v, resistance_ohm, inductance_h,
                                   self.supply_voltage_v, self.coasts, self.pwm_period_s)

    @property
    def coasts(self) -> bool:
        """Whether the bridge opens every transistor in the PWM's off-time."""
        return self.off_state == "coast"

    def __post_init__(self) -> None:
        if self.off_state not in ("drive", "coast"):
            raise ValueError(f"H-bridge off-state must be 'drive' or 'coast', got {self.off_state!r}")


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
def bridge_mean_current(duty: float, back_emf_v: float, r: float, inductance_h: float, v: float, coasts: bool,
                        period_s: float) -> float:
    """The armature's cycle-mean current (A) for a signed duty in [-1, 1] (module docstring)."""
    if not coasts:
        return (duty * v - back_emf_v) / r
    if duty < 0.0:
        return -_coasting_mean_current(-duty, -back_emf_v, r, inductance_h, v, period_s)
    return _coasting_mean_current(duty, back_emf_v, r, inductance_h, v, period_s)


@njit(cache=True)
def dc_motor_torque(state, duty: float, speed_rad_s: float, dt_s: float, k: float, r: float, inductance_h: float,
                    v: float, coasts: bool, period_s: float) -> float:
    """Shaft torque (N m) over the next ``dt_s``; ``state[0]`` is the armature current (A),
    advanced here (module docstring of :class:`DCMotor`)."""
    steady = bridge_mean_current(duty, k * speed_rad_s, r, inductance_h, v, coasts, period_s)
    if inductance_h <= 0.0:
        state[0] = steady
    else:
        state[0] = steady + (state[0] - steady) * math.exp(-dt_s * r / inductance_h)
    return k * state[0]


@njit(cache=True)
def gearbox_friction_relief(speed_rad_s: float, breakaway_nm: float, sliding_nm: float,
                            stribeck_speed_rad_s: float) -> float:
    """The torque (N m, along the motion) that lowers the joint's breakaway friction to the
    Stribeck curve at ``speed_rad_s`` (module docstring): zero at rest, F_s - F_c when fast."""
    if breakaway_nm <= sliding_nm or speed_rad_s == 0.0:
        return 0.0
    lost = (breakaway_nm - sliding_nm) * (1.0 - math.exp(-(speed_rad_s / stribeck_speed_rad_s) ** 2))
    return lost if speed_rad_s > 0.0 else -lost


def gearbox_friction_nm(speed_rad_s: float, params: RobotParams) -> float:
    """The Stribeck curve's friction (N m, opposing the motion) of a shaft sliding at
    ``speed_rad_s``: what the joint's F_s less the relief leaves."""
    d = params.drive
    return d.gearbox_breakaway_nm - abs(gearbox_friction_relief(speed_rad_s, d.gearbox_breakaway_nm,
                                                                d.gearbox_friction_nm, d.gearbox_stribeck_speed_rad_s))


@dataclass
class DCMotor:
    """Armature circuit L di/dt = V - R i - K w, torque K i, at the gearbox output.

    The bridge gives the current's periodic mean over a PWM cycle (:meth:`HBridge.mean_current`);
    the mean follows it with the electrical time constant L / R, advanced exactly over each step
    for the speed held constant (stable at any step). With ``inductance_h`` = 0 (the thesis:
    electrical time constant negligible) the current is quasi-static.
    """

    back_emf_v_s_per_rad: float
    resistance_ohm: float
    inductance_h: float = 0.0
    state: np.ndarray = field(default_factory=lambda: np.zeros(1))  # [armature current (A)]

    @classmethod
    def from_params(cls, params: RobotParams) -> "DCMotor":
        c = drive_motor_constants(params)
        return cls(c.back_emf_v_s_per_rad, c.armature_resistance_ohm, params.drive.armature_inductance_h)

    @property
    def current_a(self) -> float:
        return float(self.state[0])

    def torque(self, bridge: HBridge, duty: float, speed_rad_s: float, dt_s: float) -> float:
        """Shaft torque (N m) over the next ``dt_s`` with the bridge at ``duty`` and the shaft at
        ``speed_rad_s``."""
        return dc_motor_torque(self.state, _finite_duty(duty), float(speed_rad_s), float(dt_s),
                               self.back_emf_v_s_per_rad, self.resistance_ohm, self.inductance_h,
                               bridge.supply_voltage_v, bridge.coasts, bridge.pwm_period_s)
