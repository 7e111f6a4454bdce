"""The twin's own modes at the 1.024 ms and 2.048 ms steps: the physics with the motor models and
the tyres' contact patches linearised together (issue 26, the model card's "The 2.048 ms step").

``step_modes.py`` linearises the bare physics (``mjd_transitionFD``, the motors' torques held), so
it cannot see an instability that needs a torque law: the steering stepper's magnetic spring and
back-EMF damping, the tyres' bristle springs and dampers, all computed explicitly by the twin's
loop once a step. Here the twin's one-step map is differenced (centred) over its continuous
state: the physics' (the position's tangent and the velocity, as ``mjd_transitionFD`` does), both
steppers' phase currents, the four patches' twists and the DC motor's current. The chips' outputs
(phases, PWM duties) are held over the step and the gearbox's Stribeck relief at its value: the
chips sample every 2.048 ms and their outputs move in whole counts, so a perturbation of 1e-6
never changes them. Each step calls the same compiled laws as the loop (controllers/,
twin/tyre_patch.py) on copies of the twin's records.

States, all from the twin at the model's 1.024 ms step on the open tile floor: at rest (1 s after
the start), steering (0.05 s and 0.15 s into a 30-degree turn of the wheels from rest) and cruising
(2 s into a 0.5 m trapezoidal move). Each is linearised at both steps, as built and with the
diagnostic variants of VARIANTS (changes to the model and the map only, never to the twin):

- the stepper's rotor told to the implicit integrator: joint damping ``D = c + h k`` (its back-EMF
  damping plus the step times its magnetic stiffness), the same damping's force applied back each
  step, so the force at the step's start is the mechanism's;
- the backlash springs acting through the planetary train on the wheel and its steering body
  (``drive = (wheel - steer) / 1`` exactly, as the model's own constraint holds) instead of on the
  light drive shaft;
- the short steering-belt span (stepper to wheel 1) at half its stiffness: a diagnosis, not a model;
- the steering belt's spans told to the implicit integrator (``h k``, paid back as above).

    python benchmarks/twin_modes.py [--top N]

Prints, per variant and step, the largest |eigenvalue| away from 1 at each state and the degrees
of freedom carrying its eigenvector; then the largest eigenvalues of the as-built twin at each
state and step.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Callable, NamedTuple

import mujoco
import numpy as np

from controllers.compiled import record_array
from controllers.hctl1100 import pwm_duty
from controllers.motors import dc_motor_torque, gearbox_relief
from controllers.stepper import phase_torque, phase_volts
from model.description import RobotDescription
from model.params import DEFAULT_PARAMS, RobotParams
from model.scene import load_scene
from model.robot import describe_robot
from twin.runtime import Twin, TwinConfig
from twin.tyre_patch import apply_patches

TIMESTEPS_S = (0.001024, 0.002048)
FD_EPS = 1e-6
RIGID_TOLERANCE = 1e-4  # eigenvalues this close to 1 are the free and integrating modes, not shown
STEER_TURN_COUNTS = 900  # 30 degrees of the wheels (30 counts a degree, §6.3)
DRIVE_MOVE_M = 0.5
RECORDS = ("steer_stepper", "head_stepper", "dc_motor", "tyre_patches")
STEERING_SPANS = ("steering_belt_stepper_1", "steering_belt_1_2", "steering_belt_2_3", "steering_belt_3_stepper")


class Variant(NamedTuple):
    """A diagnostic change: of the robot's description (before the model is built), of the
    compiled model, and the damping (per dof, per tendon) the map pays back each step."""

    description: Callable[[RobotDescription, RobotParams], RobotDescription] | None = None
    model: Callable[[mujoco.MjModel, RobotParams], None] | None = None
    paid_back: Callable[[mujoco.MjModel, RobotParams], tuple[dict[int, float], dict[int, float]]] | None = None


def stepper_implicit_damping(params: RobotParams) -> float:
    """``c + h k`` of the steering stepper (N m s/rad): its back-EMF damping with two phases' currents
    answering a speed within one step, ``2 k_t^2 (1 - exp(-h R / L)) / R``, plus the step times its
    magnetic stiffness with two phases at rated current and the detent, ``N (T_hold + 4 T_detent)``
    (controllers/stepper.py)."""
    s, h = params.stepper, params.simulation.timestep_s
    back_emf = 2.0 * s.torque_constant_nm_per_a ** 2 * (1.0 - math.exp(-h * s.phase_resistance_ohm
                                                                          / s.phase_inductance_h)) / s.phase_resistance_ohm
    return back_emf + h * s.pole_pairs * (s.holding_torque_nm + 4.0 * s.detent_torque_nm)


def _rotor_implicit(model: mujoco.MjModel, params: RobotParams) -> None:
    model.dof_damping[model.joint("steer_motor").dofadr[0]] += stepper_implicit_damping(params)


def _rotor_paid_back(model: mujoco.MjModel, params: RobotParams) -> tuple[dict[int, float], dict[int, float]]:
    return {int(model.joint("steer_motor").dofadr[0]): stepper_implicit_damping(params)}, {}


def _backlash_on_wheel(description: RobotDescription, params: RobotParams) -> RobotDescription:
    drive, steer = params.wheel.planetary_drive_coefficient, params.wheel.planetary_steer_coefficient
    tendons = []
    for t in description.tendons:
        if t.name.startswith("drive_belt_"):
            k = t.name.rsplit("_", 1)[1]
            motor = dict(t.coefficients)["drive_motor"]
            t = dataclasses.replace(t, coefficients=((f"wheel_{k}", 1.0 / drive), (f"steer_{k}", -steer / drive),
                                                     ("drive_motor", motor)))
        tendons.append(t)
    return dataclasses.replace(description, tendons=tendons)


def _short_span_half(model: mujoco.MjModel, params: RobotParams) -> None:
    model.tendon_stiffness[model.tendon(STEERING_SPANS[0]).id] *= 0.5


def _spans_implicit(model: mujoco.MjModel, params: RobotParams) -> None:
    for name, damping in _spans_paid_back(model, params)[1].items():
        model.tendon_damping[name] += damping


def _spans_paid_back(model: mujoco.MjModel, params: RobotParams) -> tuple[dict[int, float], dict[int, float]]:
    h = params.simulation.timestep_s
    return {}, {int(model.tendon(n).id): h * float(model.tendon_stiffness[model.tendon(n).id]) for n in STEERING_SPANS}


def _both(*fns):
    def run(model, params):
        for fn in fns:
            fn(model, params)
    return run


def _paid_back_both(model, params):
    dofs, tendons = _rotor_paid_back(model, params)
    return dofs, {**tendons, **_spans_paid_back(model, params)[1]}


VARIANTS: dict[str, Variant] = {
    "as built": Variant(),
    "rotor implicit": Variant(model=_rotor_implicit, paid_back=_rotor_paid_back),
    "rotor implicit, backlash on the wheel": Variant(_backlash_on_wheel, _rotor_implicit, _rotor_paid_back),
    "rotor implicit, backlash on the wheel, short span 1/2": Variant(
        _backlash_on_wheel, _both(_rotor_implicit, _short_span_half), _rotor_paid_back),
    "rotor and belt spans implicit, backlash on the wheel": Variant(
        _backlash_on_wheel, _both(_rotor_implicit, _spans_implicit), _paid_back_both),
}


def twin_states() -> dict[str, Twin]:
    """The twins at the states linearised (module docstring), each at the model's own step."""
    rest = Twin(TwinConfig(), DEFAULT_PARAMS)
    rest.run_for(1.0)
    states = {"rest": rest}
    for seconds in (0.05, 0.15):
        twin = Twin(TwinConfig(), DEFAULT_PARAMS)
        twin.run_for(1.0)
        twin._steering.move_to(STEER_TURN_COUNTS)
        twin.run_for(seconds)
        states[f"steering +{seconds} s"] = twin
    cruise = Twin(TwinConfig(), DEFAULT_PARAMS)
    cruise.run_for(0.5)
    cruise._drive.trapezoidal_move(round(DRIVE_MOVE_M * DEFAULT_PARAMS.odometry.counts_per_m), 4, 5)
    cruise.run_for(2.0)
    states["cruise"] = cruise
    return states


def _labels(model: mujoco.MjModel) -> list[str]:
    names = []
    for dof in range(model.nv):
        joint = model.dof_jntid[dof]
        offset = dof - model.jnt_dofadr[joint]
        name = model.joint(joint).name
        names.append(name if model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE else f"{name}.{'xyzabc'[offset]}")
    return ([f"q:{n}" for n in names] + [f"v:{n}" for n in names] + [f"i_steer_{p}" for p in "ABCD"]
            + [f"i_head_{p}" for p in "ABCD"] + [f"twist_{k}" for k in range(4)] + ["i_dc"])


def twin_transition(source: Twin, timestep_s: float, variant: Variant = Variant()) -> tuple[np.ndarray, list[str]]:
    """The Jacobian of the twin's one-step map at ``source``'s state, at ``timestep_s`` (module
    docstring), and the name of each state coordinate."""
    params = source.params.with_changes(simulation={"timestep_s": timestep_s})
    description = describe_robot(params)
    if variant.description is not None:
        description = variant.description(description, params)
    twin = Twin(TwinConfig(), params, scene=load_scene("open", "tile", params, description))
    model = twin._model
    if variant.model is not None:
        variant.model(model, params)
    dofs, tendons = variant.paid_back(model, params) if variant.paid_back is not None else ({}, {})
    wraps = {t: [(int(model.jnt_dofadr[model.wrap_objid[w]]), float(model.wrap_prm[w]))
                 for w in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t])] for t in tendons}
    for name in RECORDS:
        record_array(getattr(twin, "_" + name).record)[0] = getattr(source, "_" + name).record
    for stepper in (twin._steer_stepper, twin._head_stepper):
        stepper.record["step_s"] = -1.0
        stepper.decay(timestep_s)
    twin._tyre_patches.record["timestep_s"] = timestep_s
    records = {name: record_array(getattr(twin, "_" + name).record) for name in RECORDS}
    start = {name: array.copy() for name, array in records.items()}
    bridge = record_array(twin._bridge.record)[0]
    steer_phases, steer_duty = int(source._steer_chip.record["phases"]), float(pwm_duty(source._steer_chip.record))
    drive_duty, head_phases = float(pwm_duty(source._drive_chip.record)), int(source._head_driver.phases)
    address = {n: (int(model.joint(n).qposadr[0]), int(model.joint(n).dofadr[0]))
               for n in ("steer_motor", "head_motor", "drive_motor")}
    actuator = {n: int(model.actuator(n).id) for n in ("steer_motor", "head_motor", "drive_motor")}
    relief = float(gearbox_relief(source._dc_motor.record, float(source._data.qvel[address["drive_motor"][1]])))
    base = mujoco.MjData(model)
    base.qpos[:], base.qvel[:] = source._data.qpos, source._data.qvel
    mujoco.mj_forward(model, base)
    nv = model.nv

    def extra() -> np.ndarray:
        return np.concatenate([records["steer_stepper"][0]["currents"], records["head_stepper"][0]["currents"],
                               records["tyre_patches"][0]["twist_rad"], [records["dc_motor"][0]["current_a"]]])

    def step(x: np.ndarray) -> np.ndarray:
        for name, array in records.items():
            array[...] = start[name]
        records["steer_stepper"][0]["currents"] = x[2 * nv:2 * nv + 4]
        records["head_stepper"][0]["currents"] = x[2 * nv + 4:2 * nv + 8]
        records["tyre_patches"][0]["twist_rad"] = x[2 * nv + 8:2 * nv + 12]
        records["dc_motor"][0]["current_a"] = x[2 * nv + 12]
        data = mujoco.MjData(model)
        data.qpos[:] = base.qpos
        mujoco.mj_integratePos(model, data.qpos, x[:nv], 1.0)
        data.qvel[:] = x[nv:2 * nv]
        mujoco.mj_forward(model, data)
        q, v = data.qpos, data.qvel
        steer, head = records["steer_stepper"][0], records["head_stepper"][0]
        data.ctrl[actuator["steer_motor"]] = phase_torque(steer, steer_phases, phase_volts(steer, steer_duty),
                                                          q[address["steer_motor"][0]], v[address["steer_motor"][1]])
        data.ctrl[actuator["head_motor"]] = phase_torque(head, head_phases, phase_volts(head, 1.0),
                                                         q[address["head_motor"][0]], v[address["head_motor"][1]])
        data.ctrl[actuator["drive_motor"]] = dc_motor_torque(records["dc_motor"][0], bridge, drive_duty,
                                                             v[address["drive_motor"][1]], timestep_s) + relief
        apply_patches(records["tyre_patches"][0], v, data.xmat, data.sensordata, data.xfrc_applied)
        for dof, damping in dofs.items():
            data.qfrc_applied[dof] += damping * v[dof]
        for tendon, damping in tendons.items():
            force = damping * sum(coef * v[dof] for dof, coef in wraps[tendon])
            for dof, coef in wraps[tendon]:
                data.qfrc_applied[dof] += coef * force
        mujoco.mj_step(model, data)
        moved = np.zeros(nv)
        mujoco.mj_differentiatePos(model, moved, 1.0, base.qpos, data.qpos)
        return np.concatenate([moved, data.qvel, extra()])

    x0 = np.concatenate([np.zeros(nv), base.qvel, extra()])
    jacobian = np.zeros((x0.size, x0.size))
    for i in range(x0.size):
        e = np.zeros(x0.size)
        e[i] = FD_EPS
        jacobian[:, i] = (step(x0 + e) - step(x0 - e)) / (2 * FD_EPS)
    return jacobian, _labels(model)


def largest(jacobian: np.ndarray, labels: list[str], top: int = 1) -> list[tuple[complex, float, list[str]]]:
    """The ``top`` eigenvalues of largest modulus away from 1, with the coordinates carrying most
    of each eigenvector."""
    values, vectors = np.linalg.eig(jacobian)
    moving = np.flatnonzero(np.abs(values - 1.0) > RIGID_TOLERANCE)
    rows = []
    for k in moving[np.argsort(-np.abs(values[moving]))][:top]:
        weight = np.abs(vectors[:, k])
        carriers = [labels[i] for i in np.argsort(-weight)[:3] if weight[i] > 0.2 * weight.max()]
        rows.append((complex(values[k]), float(abs(values[k])), carriers))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=4, help="eigenvalues per as-built table")
    args = parser.parse_args(argv)
    states = twin_states()
    print("| variant | step | " + " | ".join(states) + " |")
    print("| --- | --- |" + " --- |" * len(states))
    for label, variant in VARIANTS.items():
        for timestep in TIMESTEPS_S:
            cells = []
            for twin in states.values():
                (value, modulus, carriers), = largest(*twin_transition(twin, timestep, variant))
                cells.append(f"{modulus:.4f} ({value.real:+.3f}{value.imag:+.3f}j; {', '.join(carriers)})")
            print(f"| {label} | {1000 * timestep:.3f} ms | " + " | ".join(cells) + " |", flush=True)
    for name, twin in states.items():
        for timestep in TIMESTEPS_S:
            print(f"\nas built, {name}, step {1000 * timestep:.3f} ms\n")
            print("| eigenvalue | modulus | carried by |")
            print("| --- | --- | --- |")
            for value, modulus, carriers in largest(*twin_transition(twin, timestep), top=args.top):
                print(f"| {value.real:+.4f}{value.imag:+.4f}j | {modulus:.4f} | {', '.join(carriers)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
