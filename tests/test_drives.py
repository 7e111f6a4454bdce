"""The H-bridge, the DC drive motor and the steppers behave as physical motors."""

import math

import numpy as np
import pytest

from controllers.head_stepper import FULL_STEP_SEQUENCE, HeadStepperDriver
from controllers.hctl1100 import Reg
from controllers.motors import DCMotor, HBridge, gearbox_friction_nm, gearbox_friction_relief
from controllers.stepper import StepperMotor
from model.drive_motor import drive_motor_constants
from model.params import DEFAULT_PARAMS
from twin.runtime import Twin, TwinConfig

DT = 1.024e-3


def test_h_bridge_turns_duty_into_terminal_voltage_and_clips_at_the_supply():
    bridge = HBridge(12.0)
    assert bridge.terminal_voltage(0.5) == pytest.approx(6.0)
    assert bridge.terminal_voltage(-1.0) == pytest.approx(-12.0)
    assert bridge.terminal_voltage(1.7) == pytest.approx(12.0)


def spin_up(motor: DCMotor, duty: float, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """The motor driving the robot's effective inertia against its gearbox's friction (fitted with
    K and R, so the plant's figures hold only with it)."""
    inertia = drive_motor_constants(DEFAULT_PARAMS).effective_inertia_kg_m2
    friction = DEFAULT_PARAMS.drive.gearbox_friction_nm
    bridge = HBridge(12.0)
    w, ws = 0.0, []
    for _ in range(int(seconds / DT)):
        w += (motor.torque(bridge, duty, w, DT) - friction) / inertia * DT
        ws.append(w)
    return np.arange(1, len(ws) + 1) * DT, np.array(ws)


def test_dc_motor_reproduces_the_identified_time_constant_and_speed_per_volt():
    motor = DCMotor.from_params(DEFAULT_PARAMS)
    t, w = spin_up(motor, 1.0, 1.5)
    r, belt = DEFAULT_PARAMS.wheel.radius_m, DEFAULT_PARAMS.drive.belt_ratio
    speed = w * r * belt
    assert speed[-1] == pytest.approx(0.025 * 12.0, rel=0.01)  # K_MV = 0.025 m/(V s), §7.2
    t63 = t[np.argmax(speed >= 0.632 * speed[-1])]
    assert t63 == pytest.approx(0.15, abs=0.005)  # T_M = 0.15 s


def test_dc_motor_inductance_delays_the_current_but_not_the_steady_state():
    bridge = HBridge(12.0)
    quick = DCMotor.from_params(DEFAULT_PARAMS)
    c = drive_motor_constants(DEFAULT_PARAMS)
    slow = DCMotor(c.back_emf_v_s_per_rad, c.armature_resistance_ohm, inductance_h=0.05)
    tau = 0.05 / c.armature_resistance_ohm
    first = slow.torque(bridge, 1.0, 0.0, DT)
    assert first == pytest.approx((1 - math.exp(-DT / tau)) * quick.torque(bridge, 1.0, 0.0, DT), rel=1e-9)
    for _ in range(2000):
        slow.torque(bridge, 1.0, 0.0, DT)
    assert slow.torque(bridge, 1.0, 0.0, DT) == pytest.approx(quick.torque(bridge, 1.0, 0.0, DT), rel=1e-3)


def settled_torque(motor: StepperMotor, phases: int, angle: float, speed: float = 0.0) -> float:
    volts = motor.phase_voltages(phases, 1.0)
    for _ in range(200):
        torque = motor.torque(volts, angle, speed, DT)
    return torque


def test_stepper_holds_155_mnm_with_two_phases_and_110_with_one():
    p = DEFAULT_PARAMS.stepper
    angles = np.linspace(0, 2 * math.pi / p.pole_pairs, 241)
    two = max(abs(settled_torque(StepperMotor(p), 0b0011, a)) for a in angles)
    one = max(abs(settled_torque(StepperMotor(p), 0b0001, a)) for a in angles)
    assert two == pytest.approx(p.holding_torque_nm, rel=0.08)  # detent adds or subtracts a little
    assert one == pytest.approx(p.pull_out_torque_nm, rel=0.1)  # §6.3: pull-out 0.71 of holding


@pytest.mark.parametrize("phases, step_deg", [(0b0001, 0.0), (0b0011, 3.75), (0b0010, 7.5), (0b1000, -7.5)])
def test_stepper_rests_where_its_phases_pull(phases, step_deg):
    p = DEFAULT_PARAMS.stepper
    equilibrium = math.radians(step_deg)
    nudge = math.radians(0.5)
    assert settled_torque(StepperMotor(p), phases, equilibrium + nudge) < 0  # pushed back
    assert settled_torque(StepperMotor(p), phases, equilibrium - nudge) > 0


def test_stepper_torque_falls_with_speed():
    p = DEFAULT_PARAMS.stepper

    def mean_commutated_torque(speed: float) -> float:
        motor = StepperMotor(p)
        angle, torques = 0.0, []
        for _ in range(3000):
            electrical = (p.pole_pairs * angle) % (2 * math.pi)
            state = int(electrical / (math.pi / 4)) % 8
            phases = (0b0001, 0b0011, 0b0010, 0b0110, 0b0100, 0b1100, 0b1000, 0b1001)[(state + 2) % 8]
            torques.append(motor.torque(motor.phase_voltages(phases, 1.0), angle, speed, DT))
            angle += speed * DT
        return float(np.mean(torques[1000:]))

    slow, fast = mean_commutated_torque(1.0), mean_commutated_torque(40.0)
    assert slow > 0.09
    assert fast < 0.6 * slow


def test_unpowered_stepper_has_only_its_detent():
    p = DEFAULT_PARAMS.stepper
    angles = np.linspace(0, 2 * math.pi / p.full_steps_per_rev, 50)
    torques = [StepperMotor(p).torque((0, 0, 0, 0), a, 0.0, DT) for a in angles]
    assert max(abs(t) for t in torques) == pytest.approx(p.detent_torque_nm, rel=0.01)


def test_head_stepper_register_steps_the_four_phase_cycle():
    drive = HeadStepperDriver()
    drive.write(0xA0)  # other bits of the output register are left alone
    seen = []
    for _ in range(8):
        drive.step(+1)
        seen.append(drive.phases)
    assert seen == list(FULL_STEP_SEQUENCE[1:] + FULL_STEP_SEQUENCE + FULL_STEP_SEQUENCE[:1])
    assert drive.register & 0xF0 == 0xA0
    drive.step(-1)
    assert drive.phases == FULL_STEP_SEQUENCE[3]
    drive.release()
    assert drive.phases == 0
    with pytest.raises(ValueError, match="a byte"):
        drive.write(300)
    with pytest.raises(ValueError, match=r"\+1 or -1"):
        drive.step(2)
    assert DEFAULT_PARAMS.head_degrees_per_step() == pytest.approx(0.75)


def test_a_coasting_bridge_brakes_the_motor_only_while_it_is_on():
    """At full duty both bridges are the same; at a tenth of the duty the coasting one connects
    the motor a tenth of the time, so the back-EMF's braking at speed is a tenth as strong."""
    c = drive_motor_constants(DEFAULT_PARAMS)
    k, r = c.back_emf_v_s_per_rad, c.armature_resistance_ohm
    drive, coast = HBridge(12.0, "drive"), HBridge(12.0, "coast")
    emf = 6.0  # half the no-load speed
    for duty in (1.0, -1.0):
        assert coast.mean_current(duty, emf, r) == pytest.approx(drive.mean_current(duty, emf, r))
    assert drive.mean_current(0.0, emf, r) < 0 and coast.mean_current(0.0, emf, r) == 0.0
    assert coast.mean_current(0.1, emf, r) == pytest.approx(0.1 * (12.0 - emf) / r)
    m = DCMotor(k, r)
    assert m.torque(coast, 0.1, emf / k, DT) == pytest.approx(k * 0.1 * (12.0 - emf) / r)


def simulated_mean_current(bridge: HBridge, duty: float, emf: float, r: float, inductance: float) -> float:
    """The armature current integrated finely over many PWM cycles (on: +V; off: the diodes put
    -V across it while current flows, then it is open), averaged over the last ten."""
    v, period, steps = bridge.supply_voltage_v, bridge.pwm_period_s, 4000
    dt, i, total = bridge.pwm_period_s / steps, 0.0, 0.0
    cycles = 200
    for cycle in range(cycles):
        for n in range(steps):
            on = n < duty * steps
            terminal = v if on else (-v if i > 0 else emf)
            i = max(0.0, i + dt * (terminal - r * i - emf) / inductance) if not on else i + dt * (v - r * i - emf) / inductance
            if cycle >= cycles - 10:
                total += i * dt
    return total / (10 * period)


@pytest.mark.parametrize("duty, emf, inductance", [(0.3, 2.0, 0.5e-3), (0.8, 1.0, 5e-3), (0.5, 3.0, 0.05e-3)])
def test_the_coasting_bridges_mean_current_matches_the_circuit_integrated_over_its_cycles(duty, emf, inductance):
    """The closed form (continuous and discontinuous conduction) against a fine Euler integration
    of the armature circuit through two hundred PWM cycles."""
    bridge, r = HBridge(12.0, "coast"), 24.0
    exact = bridge.mean_current(duty, emf, r, inductance)
    assert exact == pytest.approx(simulated_mean_current(bridge, duty, emf, r, inductance), rel=0.01, abs=1e-4)
    assert -bridge.mean_current(-duty, -emf, r, inductance) == pytest.approx(exact)  # the sign pin mirrors it


def test_inductance_weakens_a_coasting_bridge_at_part_duty_only():
    """The current that outlives the on-time is returned to the supply through the diodes (the
    terminals at -V), so a long L/R takes part-duty current away; at full duty nothing changes."""
    bridge, r = HBridge(12.0, "coast"), 24.0
    currents = [bridge.mean_current(0.3, 2.0, r, inductance) for inductance in (0.0, 0.5e-3, 2e-3, 10e-3)]
    assert currents == sorted(currents, reverse=True) and currents[-1] < 0.5 * currents[0]
    assert bridge.mean_current(1.0, 2.0, r, 10e-3) == pytest.approx((12.0 - 2.0) / r)


def test_the_bridge_off_state_is_checked():
    import dataclasses

    from model.params import ParameterError

    with pytest.raises(ParameterError, match="bridge_off_state"):
        dataclasses.replace(DEFAULT_PARAMS.drive, bridge_off_state="brake").validate()
    with pytest.raises(ParameterError, match="armature_inductance_h"):
        dataclasses.replace(DEFAULT_PARAMS.drive, armature_inductance_h=-1e-3).validate()


def test_the_gearbox_friction_falls_from_breakaway_to_sliding_along_the_stribeck_curve():
    params = DEFAULT_PARAMS.with_changes(drive={"gearbox_friction_nm": 0.1, "gearbox_breakaway_ratio": 2.0,
                                                "gearbox_stribeck_speed_rad_s": 0.1})
    speeds = np.array([0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 2.0])
    friction = np.array([gearbox_friction_nm(w, params) for w in speeds])
    assert friction[0] == pytest.approx(0.2)  # at rest: the breakaway level
    assert np.all(np.diff(friction) < 0)
    assert friction[3] == pytest.approx(0.1 + 0.1 * math.exp(-1.0))  # F_c + (F_s - F_c) e^-1 at w_s
    assert friction[-1] == pytest.approx(0.1, abs=1e-9)  # sliding fast: the Coulomb level
    assert gearbox_friction_relief(-0.2, 0.2, 0.1, 0.1) == -gearbox_friction_relief(0.2, 0.2, 0.1, 0.1) < 0
    assert gearbox_friction_relief(0.2, 0.1, 0.1, 0.1) == 0.0  # ratio 1: plain Coulomb


def _drive_from_rest(params, motor_command: int, seconds: float = 0.6) -> float:
    """The robot's travel (m) with the drive chip's motor command port held at ``motor_command``."""
    twin = Twin(TwinConfig(floor="tile"), params)
    twin.run_for(0.1)
    twin.hardware.drive.idle()
    twin.hardware.drive_chip.write(Reg.MOTOR_COMMAND, 0x80 + motor_command)
    x0 = twin.experimenter.truth.xy[0]
    twin.run_for(seconds)
    return twin.experimenter.truth.xy[0] - x0


def test_a_torque_between_the_sliding_and_breakaway_levels_starts_the_drive_only_without_stiction():
    """In the twin: the motor's stall torque at the chosen command lies between F_c and F_s = 2 F_c;
    with plain Coulomb friction (ratio 1) the robot drives off, with the breakaway it stays put;
    at full power both run at the same top speed (the curve has fallen to F_c)."""
    coulomb = DEFAULT_PARAMS.with_changes(drive={"gearbox_breakaway_ratio": 1.0})
    sticky = DEFAULT_PARAMS.with_changes(drive={"gearbox_breakaway_ratio": 2.0})
    per_count = drive_motor_constants(coulomb).stall_torque_nm / 100
    f_c = coulomb.drive.gearbox_friction_nm
    command = math.ceil(1.5 * f_c / per_count)
    assert f_c < command * per_count < sticky.drive.gearbox_breakaway_nm
    assert _drive_from_rest(coulomb, command) > 0.005
    assert abs(_drive_from_rest(sticky, command)) < 0.0005
    assert _drive_from_rest(sticky, 100, 1.0) == pytest.approx(_drive_from_rest(coulomb, 100, 1.0), rel=0.02)
