"""The physics' modes at the model's 1.024 ms step and at the chips' 2.048 ms (issue 26).

MuJoCo's own linearisation of one step, ``mjd_transitionFD`` (centred differences), at two
states of the robot on the open tile floor: at rest (the `home` keyframe, settled) and cruising
(the drive motor at a constant torque until the robot runs at about 0.2 m/s). Of the
discrete-time transition matrix A, an eigenvalue of modulus above 1 is a mode that grows each
step: the step is unstable there. For each of the largest eigenvalues the table names the
degrees of freedom that carry most of its eigenvector, so the elements that diverge can be told
apart (a belt's span, a coupling, a contact).

The bare physics holds the motors' torques fixed, so it cannot show an instability that needs
the inner loop's stepper law (a stiff torque in the rotor's angle, computed once a step):
``twin_modes.py`` linearises the twin's own step, with its motor laws and the tyres' patches.
The second part runs the whole twin at rest at 2.048 ms as built and with one element changed at
a time (the belts softer, the stepper's rotor heavier, its holding torque smaller): the changes
that make it stable name the elements of the divergence. They are diagnoses, not a model.

    python benchmarks/step_modes.py [--top N] [--no-twin]

Prints one table per step and state (eigenvalues within RIGID_TOLERANCE of 1, the free and
integrating modes, left out), and whether the bare physics (no chips) run on from that state
raises a MuJoCo warning; measured, nothing assumed.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from model.params import DEFAULT_PARAMS
from model.scene import load_scene
from twin.runtime import Twin, TwinConfig, TwinNumericalError

TIMESTEPS_S = (0.001024, 0.002048)
SETTLE_S = 0.3  # at the model's own step, before the linearisation (both steps start from the same state)
CRUISE_TORQUE_FRACTION = 0.15  # CHOSEN: of the drive motor's torque limit: about 0.2 m/s after CRUISE_S
CRUISE_S = 1.5
FD_EPS = 1e-6
RIGID_TOLERANCE = 1e-4  # eigenvalues this close to 1 are the free and integrating modes (positions), not shown
SIMULATED_S = 0.5  # the bare physics (and the twin) run on at each step, to see whether it diverges
# One element changed at a time, for the twin at rest at 2.048 ms (parameter groups of model/params.py).
TWIN_VARIANTS = {
    "as built": {},
    "belts 1/4 as stiff": {"steering": {"belt_axial_stiffness_n": DEFAULT_PARAMS.steering.belt_axial_stiffness_n / 4}},
    "stepper rotor 4x the inertia": {"stepper": {"rotor_inertia_kg_m2": 4 * DEFAULT_PARAMS.stepper.rotor_inertia_kg_m2}},
    "stepper holding torque 1/4": {"stepper": {"holding_torque_nm": DEFAULT_PARAMS.stepper.holding_torque_nm / 4,
                                               "pull_out_torque_nm": DEFAULT_PARAMS.stepper.pull_out_torque_nm / 4}},
}


def settled_state(state: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qpos, qvel and ctrl of ``state`` ("rest" or "cruise"), simulated at the model's step."""
    scene = load_scene("open", "tile")
    model, data = scene.model, scene.make_data()
    seconds = SETTLE_S
    if state == "cruise":
        motor = model.actuator("drive_motor").id
        data.ctrl[motor] = CRUISE_TORQUE_FRACTION * model.actuator_ctrlrange[motor][1]
        seconds = CRUISE_S
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return data.qpos.copy(), data.qvel.copy(), data.ctrl.copy()


def dof_names(model: mujoco.MjModel) -> list[str]:
    names = []
    for dof in range(model.nv):
        joint = model.joint(model.dof_jntid[dof])
        offset = dof - model.jnt_dofadr[joint.id]
        names.append(joint.name if model.jnt_type[joint.id] != mujoco.mjtJoint.mjJNT_FREE
                     else f"{joint.name}.{'xyzabc'[offset]}")
    return names


def modes(timestep_s: float, state: tuple[np.ndarray, np.ndarray, np.ndarray], top: int) -> list[tuple]:
    """The ``top`` eigenvalues of largest modulus of one step's transition matrix, with the
    degrees of freedom carrying most of each eigenvector (position and velocity parts)."""
    params = DEFAULT_PARAMS.with_changes(simulation={"timestep_s": timestep_s})
    scene = load_scene("open", "tile", params)
    model, data = scene.model, mujoco.MjData(scene.model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = state
    mujoco.mj_forward(model, data)
    n = 2 * model.nv + model.na
    a = np.zeros((n, n))
    mujoco.mjd_transitionFD(model, data, FD_EPS, True, a, None, None, None)
    values, vectors = np.linalg.eig(a)
    moving = np.flatnonzero(np.abs(values - 1.0) > RIGID_TOLERANCE)
    order = moving[np.argsort(-np.abs(values[moving]))][:top]
    names = dof_names(model)
    rows = []
    for k in order:
        weight = np.abs(vectors[:model.nv, k]) + np.abs(vectors[model.nv:2 * model.nv, k])
        carriers = [names[i] for i in np.argsort(-weight)[:3] if weight[i] > 0.2 * weight.max()]
        rows.append((values[k], abs(values[k]), carriers))
    return rows


def first_warning(timestep_s: float, state: tuple[np.ndarray, np.ndarray, np.ndarray]) -> str:
    """The bare physics run on from ``state`` for SIMULATED_S: the first MuJoCo warning and when."""
    params = DEFAULT_PARAMS.with_changes(simulation={"timestep_s": timestep_s})
    model = load_scene("open", "tile", params).model
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.ctrl[:] = state
    for _ in range(round(SIMULATED_S / timestep_s)):
        mujoco.mj_step(model, data)
        raised = [mujoco.mjtWarning(i).name for i, w in enumerate(data.warning) if w.number]
        if raised:
            return f"{', '.join(raised)} at t = {1000 * data.time:.1f} ms"
    return f"none in {SIMULATED_S} s"


def twin_at_rest(timestep_s: float, changes: dict) -> str:
    """The whole twin at rest for SIMULATED_S at ``timestep_s``: stable, or where it diverged."""
    params = DEFAULT_PARAMS.with_changes(simulation={"timestep_s": timestep_s}, **changes)
    twin = Twin(TwinConfig(arena="open", floor="tile", seed=0), params)
    try:
        twin.run_for(SIMULATED_S)
    except TwinNumericalError as error:
        return str(error)
    return f"stable for {SIMULATED_S} s"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=6, help="eigenvalues per table (largest modulus first)")
    parser.add_argument("--no-twin", action="store_true", help="the bare physics' modes only")
    args = parser.parse_args(argv)
    for state_name in ("rest", "cruise"):
        state = settled_state(state_name)
        for timestep in TIMESTEPS_S:
            rows = modes(timestep, state, args.top)
            unstable = sum(1 for _, modulus, _ in rows if modulus > 1.0 + RIGID_TOLERANCE)
            print(f"\n{state_name}, step {1000 * timestep:.3f} ms: {unstable} growing mode(s); largest |eigenvalue| "
                  f"away from 1: {rows[0][1]:.6f}; bare physics from here: {first_warning(timestep, state)}\n")
            print("| eigenvalue | modulus | carried by |")
            print("| --- | --- | --- |")
            for value, modulus, carriers in rows:
                print(f"| {value.real:+.6f}{value.imag:+.6f}j | {modulus:.6f} | {', '.join(carriers)} |")
    if not args.no_twin:
        print(f"\nthe twin at rest at {1000 * TIMESTEPS_S[1]:.3f} ms, one element changed at a time\n")
        print("| change | result |")
        print("| --- | --- |")
        for label, changes in TWIN_VARIANTS.items():
            print(f"| {label} | {twin_at_rest(TIMESTEPS_S[1], changes)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
