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

The motor is a permanent-magnet DC motor with its gearbox, seen at the gearbox output shaft (the
model's ``drive_motor`` joint); its constants come from
:func:`model.drive_motor.drive_motor_constants`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers.hctl1100 import PWM_PERIOD_S
from model.drive_motor import drive_motor_constants
from model.params import RobotParams


@dataclass
class HBridge:
    """PWM duty (-1..1, sign from the sign pin) to the motor's terminal voltage and mean current."""

    supply_voltage_v: float = 12.0
    off_state: str = "drive"
    pwm_period_s: float = PWM_PERIOD_S

    @classmethod
    def from_params(cls, params: RobotParams) -> "HBridge":
        return cls(params.drive.supply_voltage_v, params.drive.bridge_off_state)

    def terminal_voltage(self, duty: float) -> float:
        """The terminal voltage averaged over a PWM cycle while the bridge drives it."""
        duty = max(-1.0, min(1.0, duty))
        return duty * self.supply_voltage_v

    def mean_current(self, duty: float, back_emf_v: float, resistance_ohm: float, inductance_h: float = 0.0) -> float:
        """The armature current averaged over a PWM cycle in its periodic steady state (A).

        A back-EMF above the supply (regeneration through the diodes) is left out: the drive
        never runs that fast (its top speed is the supply's).
        """
        duty = max(-1.0, min(1.0, duty))
        if self.off_state == "drive":
            return (self.terminal_voltage(duty) - back_emf_v) / resistance_ohm
        if duty < 0.0:
            return -self.mean_current(-duty, -back_emf_v, resistance_ohm, inductance_h)
        v = self.supply_voltage_v
        i_on, i_off = (v - back_emf_v) / resistance_ohm, -(v + back_emf_v) / resistance_ohm
        if duty == 0.0 or i_on <= 0.0 or i_off >= 0.0:
            return 0.0
        if inductance_h <= 0.0:
            return duty * i_on
        tau = inductance_h / resistance_ohm
        t_on = duty * self.pwm_period_s
        a, b = math.exp(-t_on / tau), math.exp(-(self.pwm_period_s - t_on) / tau)
        i_start = (i_off * (1.0 - b) + i_on * (1.0 - a) * b) / (1.0 - a * b)
        if i_start >= 0.0:  # continuous conduction: the terminals at +V, then -V, all the cycle
            return ((2.0 * duty - 1.0) * v - back_emf_v) / resistance_ohm
        i_peak = i_on * (1.0 - a)  # discontinuous: from zero, up while on, down to zero after
        t_decay = tau * math.log((i_peak - i_off) / -i_off)
        return ((v - back_emf_v) * t_on - (v + back_emf_v) * t_decay) / (resistance_ohm * self.pwm_period_s)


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
    current_a: float = 0.0

    @classmethod
    def from_params(cls, params: RobotParams) -> "DCMotor":
        c = drive_motor_constants(params)
        return cls(c.back_emf_v_s_per_rad, c.armature_resistance_ohm, params.drive.armature_inductance_h)

    def torque(self, bridge: HBridge, duty: float, speed_rad_s: float, dt_s: float) -> float:
        """Shaft torque (N m) over the next ``dt_s`` with the bridge at ``duty`` and the shaft at
        ``speed_rad_s``."""
        k, r = self.back_emf_v_s_per_rad, self.resistance_ohm
        steady = bridge.mean_current(duty, k * speed_rad_s, r, self.inductance_h)
        if self.inductance_h <= 0.0:
            self.current_a = steady
        else:
            decay = math.exp(-dt_s * r / self.inductance_h)
            self.current_a = steady + (self.current_a - steady) * decay
        return k * self.current_a
