"""The tyres' contact-patch spin model (SimulationParams.spin_resistance = "patch", twin/tyre_patch.py):
the bristle law sticks below breakaway with the stated compliance, slides at mu N above it and
follows the load (or, asked, holds each tyre's load at rest); its discretisation is stable on the lightest assembly; in the loop, a steering
move gyrates the frame on every floor with no tyre off the floor and no MuJoCo warning."""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest

from model.arenas import FLOOR_TYPES
from model.params import DEFAULT_PARAMS, ParameterError
from model.scene import PATCH_TYRES, STEERING_SHAFTS, load_scene, tyre_normal_sensor
from twin.runtime import Twin, TwinConfig
from twin.tyre_patch import TYRE_COUNT, TyrePatches, apply_patches

PATCH = DEFAULT_PARAMS  # the model's spin resistance (test_the_patch_parameters_are_validated)
SHAFTS = DEFAULT_PARAMS.with_changes(simulation={"spin_resistance": "shafts"})
LOAD_N = 13.0
AXLES = ("wheel_1", "wheel_2", "wheel_3", "odometry_wheel")  # each tyre's rolling joint
ODOMETRY = TYRE_COUNT - 1


@pytest.fixture(scope="module")
def tile_twin() -> Twin:
    return Twin(TwinConfig(arena="open", floor="tile"), PATCH)


def turn(patches: TyrePatches, tyre: int, angle_rad: float, normal_n: float = LOAD_N, steps: int = 1000,
         twist: float = 0.0) -> tuple[float, float]:
    """Turn ``tyre`` through ``angle_rad`` slowly (so the damping is negligible): the twist and torque after."""
    dt = patches.record["timestep_s"]
    omega = angle_rad / (steps * dt)
    torque = 0.0
    for _ in range(steps):
        twist, torque = patches.step(tyre, twist, omega, normal_n)
    return twist, torque


def slide_torque(patches: TyrePatches, tyre: int, normal_n: float = LOAD_N) -> float:
    return float(patches.record["spin_coefficient_m"][tyre]) * normal_n


def test_below_breakaway_the_patch_sticks_as_a_spring_of_the_stated_compliance(tile_twin):
    patches = tile_twin._tyre_patches
    theta_max = PATCH.simulation.patch_spin_compliance_rad
    assert patches.compliance_rad == theta_max
    twist, torque = turn(patches, 0, 0.05 * theta_max)
    stiffness = slide_torque(patches, 0) / theta_max
    assert torque == pytest.approx(-stiffness * 0.05 * theta_max, rel=0.03)
    assert abs(torque) < 0.06 * slide_torque(patches, 0)
    held = patches.step(0, twist, 0.0, LOAD_N)  # stopped: the twist holds, its spring's torque with it
    assert held == pytest.approx((twist, -stiffness * twist), rel=1e-12)


def test_above_breakaway_the_patch_slides_at_mu_n_and_follows_the_load(tile_twin):
    patches = tile_twin._tyre_patches
    theta_max = PATCH.simulation.patch_spin_compliance_rad
    for tyre in (0, ODOMETRY):
        for load in (LOAD_N, 2 * LOAD_N, 0.3 * LOAD_N):
            twist, torque = turn(patches, tyre, 30 * theta_max, load)
            assert torque == pytest.approx(-slide_torque(patches, tyre, load), rel=1e-3)
            if tyre == 0:  # (the castor's compliance widens at twice the load: the step's bound)
                assert twist == pytest.approx(theta_max, rel=1e-3)
            _, back = turn(patches, tyre, -30 * theta_max, load, twist=twist)
            assert back == pytest.approx(slide_torque(patches, tyre, load), rel=1e-3)
    # spun fast (omega h / theta_max = 2): the twist is advanced exactly, never beyond theta_max
    fast = 2 * theta_max / float(patches.record["timestep_s"])
    assert patches.step(0, 0.0, fast, LOAD_N)[0] == pytest.approx(theta_max * (1 - math.exp(-2)), rel=1e-12)
    twist, torque = turn(patches, 0, 10 * theta_max)
    assert patches.step(0, twist, 1.0, 0.0) == (0.0, 0.0)  # off the floor: no torque, the tread relaxes
    # the load halved under a full twist: the torque follows it at once (the stiffness is mu N / theta_max)
    assert patches.step(0, twist, 0.0, LOAD_N / 2)[1] == pytest.approx(torque / 2, rel=1e-4)


@pytest.mark.parametrize("tyre", [0, ODOMETRY])
@pytest.mark.parametrize("load", [LOAD_N, 20 * LOAD_N])
def test_the_discretisation_is_stable_on_the_bare_assembly(tile_twin, tyre, load):
    """The patch alone on its assembly's inertia (the odometry castor's is 6e-6 kg m^2),
    integrated as MuJoCo does (semi-implicit Euler, the torque explicit): the swing dies out at
    any load, where a plain explicit spring and damper would grow."""
    patches = tile_twin._tyre_patches
    inertia, dt = float(patches.record["inertia_kg_m2"][tyre]), float(patches.record["timestep_s"])
    omega, twist, angle, peak_late = 0.5, 0.0, 0.0, 0.0
    for n in range(3000):
        twist, torque = patches.step(tyre, twist, omega, load)
        omega += dt * torque / inertia
        angle += dt * omega
        if n >= 2000:
            peak_late = max(peak_late, abs(omega))
    assert math.isfinite(angle) and peak_late < 1e-3
    assert abs(twist) <= max(patches.compliance_rad, slide_torque(patches, tyre, load) * dt * dt / inertia) + 1e-15


def test_a_twist_is_held_at_rest_and_rolled_out_over_the_relaxation_length(tile_twin):
    """A stuck tyre keeps its twist while nothing moves; rolling (no spin) renews the patch, so
    the twist decays by e over the relaxation length rolled (model/params.py)."""
    patches = tile_twin._tyre_patches
    dt, length = patches.record["timestep_s"], PATCH.simulation.patch_relaxation_length_m
    twist0 = 0.5 * patches.compliance_rad
    held, _ = patches.step(0, twist0, 0.0, LOAD_N)
    assert held == twist0
    speed = 0.1  # m/s
    twist, steps = twist0, round(length / speed / dt)
    for _ in range(steps):
        twist, torque = patches.step(0, twist, 0.0, LOAD_N, speed)
    assert twist == pytest.approx(twist0 * math.exp(-steps * dt * speed / length), rel=1e-9)  # e over ~one length
    assert abs(torque) < slide_torque(patches, 0, LOAD_N) / 2


def test_the_patch_mode_leaves_the_shafts_their_bearings_and_reads_each_tyres_load():
    scene = load_scene("open", "tile", PATCH)
    model, data = scene.model, scene.make_data()
    bearings = PATCH.steering.shaft_bearing_friction_nm
    assert all(model.dof_frictionloss[model.joint(j).dofadr[0]] == bearings for j in STEERING_SHAFTS)
    floor = model.geom("floor").id
    assert model.geom_condim[floor] == 3 and model.geom_friction[floor][1] < 1e-4
    for _ in range(100):
        mujoco.mj_step(model, data)
    force = np.zeros(6)
    for geom, _, _ in PATCH_TYRES:
        normal = sum(mujoco.mj_contactForce(model, data, i, force) or force[0] for i in range(data.ncon)
                     if {data.contact[i].geom1, data.contact[i].geom2} == {floor, model.geom(geom).id})
        address = model.sensor_adr[model.sensor(tyre_normal_sensor(geom)).id]
        assert normal > 3.0
        assert -data.sensordata[address + 2] == pytest.approx(normal, rel=1e-6)


def test_the_loop_applies_the_law_to_each_tyres_spin_and_load():
    """Replay: the loop's twist and torque at each step are the law's for the wheel body's spin
    about the vertical (MuJoCo's own, from a forward pass), the contact sensor's load and the
    tyre's rolling speed (its axle's rate times its radius)."""
    twin = Twin(TwinConfig(arena="open", floor="tile"), PATCH)
    patches, model = twin._tyre_patches, twin._model
    twin.run_for(0.2)
    twin.hardware.steering.move_to(round(90 * PATCH.steering.counts_per_wheel_degree))
    twin.run_for(0.3)
    velocity, compared = np.zeros(6), 0
    for _ in range(20):
        probe = copy.copy(twin._data)
        mujoco.mj_forward(model, probe)
        expected = []
        for tyre, (_, body, _) in enumerate(PATCH_TYRES):
            mujoco.mj_objectVelocity(model, probe, mujoco.mjtObj.mjOBJ_BODY, model.body(body).id, velocity, 0)
            normal = -twin._data.sensordata[patches.record["normal_address"][tyre] + 2]
            axle = twin._data.qvel[model.joint(AXLES[tyre]).dofadr[0]]
            rolling = axle * (PATCH.wheel.radius_m if tyre < ODOMETRY else PATCH.odometry.rolling_radius_m)
            expected.append(patches.step(tyre, patches.twist_rad[tyre], velocity[2], normal, rolling))
        twin.step()
        for tyre, (twist, torque) in enumerate(expected):
            assert patches.twist_rad[tyre] == pytest.approx(twist, rel=1e-3, abs=1e-7)
            assert patches.torque_nm[tyre] == pytest.approx(torque, rel=1e-3, abs=1e-6)
            assert twin._data.xfrc_applied[patches.record["body"][tyre], 5] == patches.torque_nm[tyre]
            compared += abs(torque) > 1e-3
    assert compared > 40  # the tyres were turning under load, not idle


def test_elsewhere_the_loop_applies_no_patch_torque():
    twin = Twin(TwinConfig(arena="open", floor="tile"), SHAFTS)
    assert twin._tyre_patches.count == 0
    twin.hardware.steering.move_to(round(90 * DEFAULT_PARAMS.steering.counts_per_wheel_degree))
    twin.run_for(0.3)
    assert not twin._data.xfrc_applied.any()


@pytest.mark.parametrize("floor", list(FLOOR_TYPES))
def test_a_steering_move_slides_the_patches_with_every_tyre_on_the_floor(floor):
    twin = Twin(TwinConfig(arena="open", floor=floor), PATCH)
    patches = twin._tyre_patches
    twin.run_for(0.2)
    assert patches.count == TYRE_COUNT and np.all(patches.stiffness_bound_margin(patches.normal_n) > 1)
    target = round(90 * PATCH.steering.counts_per_wheel_degree)
    twin.hardware.steering.move_to(target)
    least, largest_ratio = math.inf, 0.0
    for _ in range(round(1.4 / twin._model.opt.timestep)):
        twin.step()  # a MuJoCo warning raises here
        normal = patches.normal_n
        least = min(least, float(normal.min()))
        slide = FLOOR_TYPES[floor].friction[1] * normal
        largest_ratio = max(largest_ratio, float(np.max(np.abs(patches.torque_nm) / slide)))
    assert least > 1.0  # no tyre off the floor at any step
    assert 0.95 < largest_ratio <= 1.0 + 1e-12  # the tyres slid, at mu N, never beyond
    assert twin.hardware.steer_chip.actual_position > 0.6 * target  # the wheels turned


def test_the_patch_parameters_are_validated():
    assert PATCH.simulation.spin_resistance == "patch"
    with pytest.raises(ParameterError, match="one of shafts, contact, patch"):
        DEFAULT_PARAMS.with_changes(simulation={"spin_resistance": "tyres"})
    with pytest.raises(ParameterError, match="patch_spin_compliance_rad"):
        DEFAULT_PARAMS.with_changes(simulation={"patch_spin_compliance_rad": 0.0})
    with pytest.raises(ParameterError, match="patch_spin_damping_ratio"):
        DEFAULT_PARAMS.with_changes(simulation={"patch_spin_damping_ratio": -0.1})
    with pytest.raises(ParameterError, match="patch_spin_damping_ratio"):
        DEFAULT_PARAMS.with_changes(simulation={"patch_spin_damping_ratio": "high"})
    assert PATCH.simulation.patch_load == "contact"
    with pytest.raises(ParameterError, match="SimulationParams.patch_load: one of contact, static"):
        DEFAULT_PARAMS.with_changes(simulation={"patch_load": "dynamic"})


@pytest.mark.parametrize("load", ["contact", "static"])
def test_a_static_patch_load_holds_the_torque_when_the_contact_load_changes(load):
    """The loop's step from one state with every contact sensor's load halved: with the load at
    rest ("static") each tyre's torque is unchanged, the load the static one; with the contact's
    it follows the sensor."""
    twin = Twin(TwinConfig(arena="open", floor="tile"), PATCH.with_changes(simulation={"patch_load": load}))
    patches = twin._tyre_patches
    twin.run_for(0.2)
    twin.hardware.steering.move_to(round(90 * PATCH.steering.counts_per_wheel_degree))
    twin.run_for(0.3)  # the tyres turning under load
    torques, loads = [], []
    for scale in (1.0, 0.5):
        record = np.array([patches.record])  # the same state each time
        sensordata = twin._data.sensordata.copy()
        sensordata[record["normal_address"][0] + 2] *= scale
        xfrc = np.zeros_like(twin._data.xfrc_applied)
        apply_patches(record[0], twin._data.qvel, twin._data.xmat, sensordata, xfrc)
        torques.append(xfrc[record["body"][0], 5])
        loads.append(record["normal_n"][0].copy())
    assert np.all(np.abs(torques[0]) > 0.5 * FLOOR_TYPES["tile"].friction[1] * loads[0])  # twisted well into the law
    if load == "static":
        assert np.array_equal(torques[0], torques[1])
        assert np.array_equal(loads[0], loads[1]) and np.array_equal(loads[0], patches.static_load_n)
    else:
        assert np.all(np.abs(torques[1]) < 0.9 * np.abs(torques[0]))
        assert loads[1] == pytest.approx(loads[0] / 2, rel=1e-12)
