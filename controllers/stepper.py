"""A 4-phase permanent-magnet stepper as a physical motor (§6.3, §6.4.4, controllers.md).

Torque comes from the phase currents and the rotor angle, not from a commanded position:

    T = -k_t sum_p i_p sin(N theta - p pi/2) - T_detent sin(4 N theta),   p = 0..3 for A..D,

with N = 12 electrical cycles per revolution (48 steps). Phases A/C and B/D are the two halves
of the two windings, so A alone holds at theta = 0, B alone one full step (7.5 degrees) on, A+B
half way. Each phase's current follows L di/dt = V_p - R i - e_p with its back-EMF
e_p = -k_t w sin(N theta - p pi/2), advanced exactly over each step with the speed held; a
unipolar drive cannot reverse a phase's current, so it is clipped at zero (the flyback diode).
Consequences, none imposed: two phases at rated current hold 155 mNm, one phase 110 mNm (the
pull-out torque of §6.3), the torque falls with speed as the back-EMF rises and the current
lags, and an overloaded rotor slips a torque cycle rather than holding a position.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.compiled import njit
from model.params import StepperParams


@njit(cache=True)
def stepper_torque(currents, v_a: float, v_b: float, v_c: float, v_d: float, angle: float, speed: float, k: float,
                   n: float, r: float, decay: float, detent: float) -> float:
    """Rotor torque (N m) with phase voltages A..D; ``currents`` (A) advanced over the step whose
    current decay factor is ``decay`` = exp(-dt R / L) (module docstring)."""
    electrical = n * angle
    s0, c0 = math.sin(electrical), math.cos(electrical)
    ks = k * speed
    total = 0.0
    for p in range(4):
        # sin(N theta - p pi/2) for p = 0..3: s, -c, -s, c
        shape = s0 if p == 0 else (-c0 if p == 1 else (-s0 if p == 2 else c0))
        v = v_a if p == 0 else (v_b if p == 1 else (v_c if p == 2 else v_d))
        steady = (v + ks * shape) / r
        i = steady + (currents[p] - steady) * decay
        if i < 0.0:
            i = 0.0
        currents[p] = i
        total -= k * i * shape
    return total - detent * math.sin(4.0 * electrical)


@njit(cache=True)
def phase_torque(currents, phases: int, volts: float, angle: float, speed: float, k: float, n: float, r: float,
                 decay: float, detent: float) -> float:
    """:func:`stepper_torque` with ``volts`` on the phases whose bits (bit 0 = A) are set."""
    return stepper_torque(currents, volts if phases & 1 else 0.0, volts if phases & 2 else 0.0,
                          volts if phases & 4 else 0.0, volts if phases & 8 else 0.0, angle, speed, k, n, r, decay,
                          detent)


class StepperMotor:
    """One stepper; feed it phase voltages each physics step, get the rotor torque."""

    __slots__ = ("params", "_currents_array", "_k", "_n", "_r", "_l", "_detent", "_dt", "_decay")

    def __init__(self, params: StepperParams):
        self.params = params
        self._currents_array = np.zeros(4)
        self._k = params.torque_constant_nm_per_a
        self._n = params.pole_pairs
        self._r = params.phase_resistance_ohm
        self._l = params.phase_inductance_h
        self._detent = params.detent_torque_nm
        self._dt = -1.0
        self._decay = 0.0

    def torque(self, phase_voltages: tuple[float, float, float, float], angle_rad: float, speed_rad_s: float,
               dt_s: float) -> float:
        """Rotor torque (N m) over the next ``dt_s`` with the given phase voltages (A..D)."""
        v_a, v_b, v_c, v_d = (float(v) for v in phase_voltages)
        return stepper_torque(self._currents_array, v_a, v_b, v_c, v_d, float(angle_rad), float(speed_rad_s),
                              self._k, self._n, self._r, self.decay(dt_s), self._detent)

    def decay(self, dt_s: float) -> float:
        """The phase currents' decay factor over a step of ``dt_s``: exp(-dt R / L)."""
        if dt_s != self._dt:
            self._dt, self._decay = dt_s, math.exp(-dt_s * self._r / self._l)
        return self._decay

    def torque_from_phases(self, phases: int, duty: float, angle_rad: float, speed_rad_s: float, dt_s: float) -> float:
        """:meth:`torque` for the phases (bit 0 = A) powered at a PWM duty."""
        return phase_torque(self._currents_array, int(phases), self.volts(duty), float(angle_rad),
                            float(speed_rad_s), self._k, self._n, self._r, self.decay(dt_s), self._detent)

    def volts(self, duty: float) -> float:
        """The phase voltage at a PWM duty (its magnitude, at most 1); a non-finite duty is an error."""
        if not math.isfinite(duty):
            raise ValueError(f"PWM duty must be a finite number, got {duty}")
        return self.params.supply_voltage_v * min(1.0, abs(duty))

    @property
    def currents(self) -> np.ndarray:
        """The four phase currents (A), A..D."""
        return self._currents_array

    def phase_voltages(self, phases: int, duty: float) -> tuple[float, float, float, float]:
        """Voltages of the four phases (bit 0 = A) gated by a PWM duty 0..1 from the supply."""
        v = self.volts(duty)
        return (v if phases & 1 else 0.0, v if phases & 2 else 0.0, v if phases & 4 else 0.0,
                v if phases & 8 else 0.0)
