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

import dataclasses
import math

import numpy as np

from controllers.compiled import new_record, njit
from model.params import StepperParams


# A stepper's record: its electrical constants (from its StepperParams), the decay factor of its
# phase currents over the physics step ``step_s``, and its state, the four phase currents (A).
STEPPER_RECORD = np.dtype([("torque_constant_nm_per_a", np.float64), ("pole_pairs", np.float64),
                           ("phase_resistance_ohm", np.float64), ("phase_inductance_h", np.float64),
                           ("detent_torque_nm", np.float64), ("supply_voltage_v", np.float64),
                           ("step_s", np.float64), ("decay", np.float64), ("currents", np.float64, (4,))])


@njit(cache=True)
def stepper_torque(stepper, v_a: float, v_b: float, v_c: float, v_d: float, angle: float, speed: float) -> float:
    """Rotor torque (N m) of the stepper whose record is ``stepper`` with phase voltages A..D;
    its currents (A) advanced over the step whose decay factor is ``stepper.decay`` =
    exp(-dt R / L) (module docstring)."""
    k, r, currents = stepper.torque_constant_nm_per_a, stepper.phase_resistance_ohm, stepper.currents
    electrical = stepper.pole_pairs * angle
    s0, c0 = math.sin(electrical), math.cos(electrical)
    ks = k * speed
    decay = stepper.decay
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
    return total - stepper.detent_torque_nm * math.sin(4.0 * electrical)


@njit(cache=True)
def phase_volts(stepper, duty: float) -> float:
    """The phase voltage at a PWM duty (its magnitude, at most 1) from the stepper's supply."""
    return stepper.supply_voltage_v * min(1.0, abs(duty))


@njit(cache=True)
def phase_torque(stepper, phases: int, volts: float, angle: float, speed: float) -> float:
    """:func:`stepper_torque` with ``volts`` on the phases whose bits (bit 0 = A) are set."""
    return stepper_torque(stepper, volts if phases & 1 else 0.0, volts if phases & 2 else 0.0,
                          volts if phases & 4 else 0.0, volts if phases & 8 else 0.0, angle, speed)


class StepperMotor:
    """One stepper; feed it phase voltages each physics step, get the rotor torque.

    A view over :attr:`record` (:data:`STEPPER_RECORD`): setting :attr:`params` (or one of its
    electrical constants through the properties of the same names) changes what the twin's
    compiled loop uses for this stepper; each stepper has its own record."""

    __slots__ = ("record", "_params")

    def __init__(self, params: StepperParams):
        self.record = new_record(STEPPER_RECORD)
        self.record["step_s"] = -1.0
        self.params = params

    @property
    def params(self) -> StepperParams:
        """The stepper's parameter set (model/params.py)."""
        return self._params

    @params.setter
    def params(self, params: StepperParams) -> None:
        if not isinstance(params, StepperParams):
            raise ValueError(f"a stepper's params must be a StepperParams, got {type(params).__name__}")
        params.validate()
        self._params = params
        r = self.record
        r["torque_constant_nm_per_a"], r["pole_pairs"] = params.torque_constant_nm_per_a, params.pole_pairs
        r["phase_resistance_ohm"], r["phase_inductance_h"] = params.phase_resistance_ohm, params.phase_inductance_h
        r["detent_torque_nm"], r["supply_voltage_v"] = params.detent_torque_nm, params.supply_voltage_v
        if r["step_s"] > 0:
            r["decay"] = math.exp(-float(r["step_s"]) * self._params.phase_resistance_ohm / self._params.phase_inductance_h)

    def torque(self, phase_voltages: tuple[float, float, float, float], angle_rad: float, speed_rad_s: float,
               dt_s: float) -> float:
        """Rotor torque (N m) over the next ``dt_s`` with the given phase voltages (A..D)."""
        v_a, v_b, v_c, v_d = (float(v) for v in phase_voltages)
        self.decay(dt_s)
        return stepper_torque(self.record, v_a, v_b, v_c, v_d, float(angle_rad), float(speed_rad_s))

    def decay(self, dt_s: float) -> float:
        """The phase currents' decay factor over a step of ``dt_s``, exp(-dt R / L), kept in the
        record for that step (the twin sets its physics step once)."""
        r = self.record
        if dt_s != r["step_s"]:
            r["step_s"], r["decay"] = dt_s, math.exp(-dt_s * self._params.phase_resistance_ohm
                                                     / self._params.phase_inductance_h)
        return float(r["decay"])

    def torque_from_phases(self, phases: int, duty: float, angle_rad: float, speed_rad_s: float, dt_s: float) -> float:
        """:meth:`torque` for the phases (bit 0 = A) powered at a PWM duty."""
        volts = self.volts(duty)
        self.decay(dt_s)
        return phase_torque(self.record, int(phases), volts, float(angle_rad), float(speed_rad_s))

    def volts(self, duty: float) -> float:
        """The phase voltage at a PWM duty (its magnitude, at most 1); a non-finite duty is an error."""
        if not math.isfinite(duty):
            raise ValueError(f"PWM duty must be a finite number, got {duty}")
        return float(phase_volts(self.record, float(duty)))

    @property
    def currents(self) -> np.ndarray:
        """The four phase currents (A), A..D (a view into the record)."""
        return self.record["currents"]

    def phase_voltages(self, phases: int, duty: float) -> tuple[float, float, float, float]:
        """Voltages of the four phases (bit 0 = A) gated by a PWM duty 0..1 from the supply."""
        v = self.volts(duty)
        return (v if phases & 1 else 0.0, v if phases & 2 else 0.0, v if phases & 4 else 0.0,
                v if phases & 8 else 0.0)


def _params_property(name: str) -> property:
    def get(self: StepperMotor) -> float:
        return getattr(self._params, name)

    def set_(self: StepperMotor, value: float) -> None:
        try:
            self.params = dataclasses.replace(self._params, **{name: value})
        except TypeError as error:
            raise ValueError(f"StepperMotor.{name}: {error}") from None

    return property(get, set_, doc=f"the stepper's {name} (sets its params)")


for _name in ("supply_voltage_v", "phase_resistance_ohm", "phase_inductance_h", "detent_torque_nm", "holding_torque_nm"):
    setattr(StepperMotor, _name, _params_property(_name))
