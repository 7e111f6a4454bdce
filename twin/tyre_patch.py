"""The tyres' contact patches resisting spin about the floor's normal (issue 24's second way:
``SimulationParams.spin_resistance = "patch"``), compiled, called by the inner loop before
every physics step.

Per tyre (the three drive wheels and the odometry wheel) a bristle (LuGre-type) state, the
patch's twist ``theta`` about the vertical, with the tyre's spin rate ``omega`` and its rolling
speed ``v`` (its axle's rate times its radius)::

    d theta / dt = omega - (|omega| / theta_max + |v| / L) theta
    torque       = -(k theta + c d theta / dt),  k = mu_spin N / theta_max,  c = 2 zeta sqrt(k J)

Rolling renews the patch: the tread that leaves it takes its twist with it, so a stored twist
decays over the rolling distance ``L``, the patch's length (the relaxation length of tyre
models; ``SimulationParams.patch_relaxation_length_m``, CHOSEN there). Without it a tyre
twisted by a turn would keep its twist, and push back on the steering, for as long as it
rolled. A steering turn with the drive held rolls each offset wheel round its contact circle,
so even a pure turn renews the patch a little (``|v| / L`` against ``|omega| / theta_max``).

``N`` is that tyre's normal force from MuJoCo's contact at the previous step (a contact sensor,
model/scene.py); with ``SimulationParams.patch_load = "static"`` it is instead the tyre's load at
rest (the drive wheels' :func:`model.scene.static_wheel_load_n`, the odometry spring's preload)
whenever the tyre touches the floor, so that the torque cannot follow load transfer (the drift
budget's comparison, experiments/suite/drift_budget.py); ``mu_spin`` the floor's spin coefficient (m), ``theta_max`` the stated compliance
and ``zeta`` the damping ratio (SimulationParams, CHOSEN there), ``J`` the inertia of what the
tyre's spin turns (the steering assembly's, or the odometry castor's, ``dof_M0``). Below
breakaway the patch is a spring of stiffness ``k`` (it sticks, twisting at most ``theta_max``);
sliding (not rolling), ``theta`` settles at ``theta_max`` and the torque at ``mu_spin N``. The torque is
applied about the world's vertical to the wheel body (``xfrc_applied``); the floor takes the
reaction, so a sticking tyre turns the frame.

The discretisation, and why a plain explicit one fails. The torque enters MuJoCo as an external
force, so it is explicit in the step h: a stuck patch is a spring k and damper c on the inertia J
integrated by semi-implicit Euler, stable only while k h^2 / J + 2 c h / J < 4. On the odometry
castor (J = 6e-6 kg m^2, h = 1.024 ms, J / h^2 = 6 N m/rad) a compliance that is stiff for the
drive wheels breaks it; a damper set from the ratio alone gives c h / J near 1 there; and the
bristle's relaxation rate |omega| / theta_max reaches 1 / h at a few rad/s, where an Euler
update of theta overshoots past theta_max and the torque past mu N. So:

- theta is advanced exactly over the step for omega and v held (an exponential towards
  omega / (|omega| / theta_max + |v| / L), within +/-theta_max): never beyond theta_max at any
  speed, so the torque never beyond mu N;
- the stiffness is bounded by the step, k <= J / h^2 (k h^2 / J <= 1), by widening the
  compliance (theta_max' = mu N h^2 / J) where the load would make it stiffer, so that the
  breakaway torque stays mu N; with the stated compliance and the static loads the bound is
  not reached (``stiffness_bound_margin``);
- the damping is limited so that c h / J <= 1/2;
together k h^2 / J + 2 c h / J <= 2, half the stability limit. The torque is held within
+/-mu N: the damper, which acts while the patch twists, could otherwise push it past the
breakaway on the smooth floor (mu N 0.03 N m against c omega up to 0.08 N m at the stepper's
step pulses), more than a patch can pass to the floor.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from controllers.compiled import new_record, njit, record_property
from model.arenas import FloorType
from model.params import RobotParams
from model.scene import PATCH_TYRES, static_wheel_load_n, tyre_normal_sensor

TYRE_COUNT = len(PATCH_TYRES)
ROLLING_JOINTS = ("wheel_1", "wheel_2", "wheel_3", "odometry_wheel")  # each tyre's axle, PATCH_TYRES' order
DAMPING_STEP_BOUND = 0.5  # the largest c h / J (module docstring)
STIFFNESS_STEP_BOUND = 1.0  # the largest k h^2 / J

# The patches' record: the law's parameters, per tyre where the model is (wheel body, the dof its
# spin turns and that dof's axis in the chassis' frame, the inertia, the contact sensor's
# address, the load at rest), and the state (twist) with the last normal force and torque, for the reader.
TYRE_PATCH_RECORD = np.dtype([
    ("count", np.int64),  # tyres modelled (0: the spin resistance is elsewhere)
    ("load_from_contact", np.int64),  # 1: the contact's normal force; 0: the load at rest (SimulationParams.patch_load)
    ("static_load_n", np.float64, (TYRE_COUNT,)),
    ("compliance_rad", np.float64), ("damping_ratio", np.float64), ("timestep_s", np.float64),
    ("relaxation_length_m", np.float64),  # the rolling distance over which a twist decays (SimulationParams)
    ("roll_dof", np.int64, (TYRE_COUNT,)), ("roll_radius_m", np.float64, (TYRE_COUNT,)),  # the tyre's axle, radius
    ("spin_coefficient_m", np.float64, (TYRE_COUNT,)), ("inertia_kg_m2", np.float64, (TYRE_COUNT,)),
    ("body", np.int64, (TYRE_COUNT,)), ("spin_dof", np.int64, (TYRE_COUNT,)),
    ("spin_axis", np.float64, (TYRE_COUNT, 3)), ("normal_address", np.int64, (TYRE_COUNT,)),
    ("chassis_body", np.int64), ("root_angular_address", np.int64),
    ("twist_rad", np.float64, (TYRE_COUNT,)), ("normal_n", np.float64, (TYRE_COUNT,)),
    ("torque_nm", np.float64, (TYRE_COUNT,)),
])


@njit(cache=True)
def patch_law(twist: float, omega: float, normal_n: float, spin_coefficient_m: float, compliance_rad: float,
              damping_ratio: float, inertia: float, dt: float, rolling_m_s: float = 0.0,
              relaxation_length_m: float = math.inf) -> tuple[float, float]:
    """One step of one patch (module docstring): the twist after ``dt`` and the torque (N m,
    about the vertical, on the tyre) for spin rate ``omega`` (rad/s), load ``normal_n`` (N) and
    rolling speed ``rolling_m_s`` (m/s) over a patch of relaxation length ``relaxation_length_m``
    (by default neither: the patch of a tyre that does not roll)."""
    if normal_n <= 0.0:
        return 0.0, 0.0  # off the floor: the tread relaxes
    slide_torque = spin_coefficient_m * normal_n
    theta_max = max(compliance_rad, slide_torque * dt * dt / (STIFFNESS_STEP_BOUND * inertia))
    k = slide_torque / theta_max
    twist = min(max(twist, -theta_max), theta_max)  # a fallen load lets the patch slip back
    after = twist
    rate = abs(omega) / theta_max + abs(rolling_m_s) / relaxation_length_m  # d theta/dt = omega - rate theta
    if rate > 0.0:
        target = omega / rate
        after = target + (twist - target) * math.exp(-rate * dt)
    c = min(2.0 * damping_ratio * math.sqrt(k * inertia), DAMPING_STEP_BOUND * inertia / dt)
    torque = -(k * after + c * (after - twist) / dt)
    return after, min(max(torque, -slide_torque), slide_torque)


@njit(cache=True)
def patch_load_n(patches, tyre: int, contact_normal_n: float) -> float:
    """The load (N) tyre ``tyre``'s patch is given for its contact's normal force ``contact_normal_n``:
    that force, or (``load_from_contact`` 0) the tyre's load at rest while it touches the floor."""
    if patches.load_from_contact == 0 and contact_normal_n > 0.0:
        return patches.static_load_n[tyre]
    return contact_normal_n


@njit(cache=True)
def apply_patches(patches, qvel, xmat, sensordata, xfrc_applied) -> None:
    """Advance every tyre's patch over the coming step and set its torque about the world's
    vertical on its wheel body (``xfrc_applied``); the load is the contact sensor's normal force
    (or the load at rest, :func:`patch_load_n`)."""
    dt = patches.timestep_s
    root = patches.root_angular_address
    chassis = patches.chassis_body
    for i in range(patches.count):
        dof = patches.spin_dof[i]
        omega = 0.0  # the wheel body's angular velocity about the world's vertical
        for j in range(3):
            omega += xmat[chassis, 6 + j] * (qvel[root + j] + patches.spin_axis[i, j] * qvel[dof])
        normal = patch_load_n(patches, i, -sensordata[patches.normal_address[i] + 2])  # the floor's push, world z
        rolling = qvel[patches.roll_dof[i]] * patches.roll_radius_m[i]
        twist, torque = patch_law(patches.twist_rad[i], omega, normal, patches.spin_coefficient_m[i],
                                  patches.compliance_rad, patches.damping_ratio, patches.inertia_kg_m2[i], dt,
                                  rolling, patches.relaxation_length_m)
        patches.twist_rad[i], patches.normal_n[i], patches.torque_nm[i] = twist, max(normal, 0.0), torque
        xfrc_applied[patches.body[i], 5] = torque


class TyrePatches:
    """The contact patches of the four tyres; a view over :attr:`record` (:data:`TYRE_PATCH_RECORD`),
    which the twin's compiled loop advances with :func:`apply_patches`. Where the spin resistance
    is not ``"patch"`` it models no tyre (``count`` 0) and the loop applies nothing."""

    __slots__ = ("record",)

    count = record_property("count", int, "the tyres modelled (0: none)")
    compliance_rad = record_property("compliance_rad", float, "the patch's twist at sliding (rad)")
    damping_ratio = record_property("damping_ratio", float, "the stuck patch's damping ratio")

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, params: RobotParams, floor: FloorType):
        r = self.record = new_record(TYRE_PATCH_RECORD)
        sim = params.simulation
        r["compliance_rad"], r["damping_ratio"] = sim.patch_spin_compliance_rad, sim.patch_spin_damping_ratio
        r["timestep_s"] = model.opt.timestep
        r["relaxation_length_m"] = sim.patch_relaxation_length_m
        r["load_from_contact"] = int(sim.patch_load == "contact")
        r["static_load_n"] = [static_wheel_load_n(params)] * (TYRE_COUNT - 1) + [params.odometry.spring_preload_n]
        if sim.spin_resistance != "patch":
            return
        chassis = model.body("chassis").id
        r["chassis_body"] = chassis
        r["root_angular_address"] = int(model.joint("root").dofadr[0]) + 3
        to_chassis = data.xmat[chassis].reshape(3, 3).T
        for i, (geom, body, joint) in enumerate(PATCH_TYRES):
            j = model.joint(joint)
            r["body"][i] = model.body(body).id
            r["spin_dof"][i] = int(j.dofadr[0])
            r["spin_axis"][i] = to_chassis @ data.xaxis[j.id]
            r["inertia_kg_m2"][i] = model.dof_M0[j.dofadr[0]]
            r["normal_address"][i] = int(model.sensor_adr[model.sensor(tyre_normal_sensor(geom)).id])
            r["spin_coefficient_m"][i] = floor.friction[1]
            r["roll_dof"][i] = int(model.joint(ROLLING_JOINTS[i]).dofadr[0])
        r["roll_radius_m"] = [params.wheel.radius_m] * (TYRE_COUNT - 1) + [params.odometry.rolling_radius_m]
        r["count"] = TYRE_COUNT

    @property
    def twist_rad(self) -> np.ndarray:
        """Each tyre's patch twist (rad): drive wheels 1-3, then the odometry wheel."""
        return self.record["twist_rad"].copy()

    @property
    def normal_n(self) -> np.ndarray:
        """The load (N) each patch last used: its contact's normal force, or its load at rest
        (``SimulationParams.patch_load``)."""
        return self.record["normal_n"].copy()

    @property
    def torque_nm(self) -> np.ndarray:
        """The torque (N m, about the vertical, on the wheel) each patch last applied."""
        return self.record["torque_nm"].copy()

    @property
    def static_load_n(self) -> np.ndarray:
        """Each tyre's load at rest (N), the patch's load where ``SimulationParams.patch_load`` is "static"."""
        return self.record["static_load_n"].copy()

    def load_n(self, tyre: int, contact_normal_n: float) -> float:
        """The load (N) the loop gives tyre ``tyre``'s patch for its contact's normal force (:func:`patch_load_n`)."""
        return float(patch_load_n(self.record, tyre, float(contact_normal_n)))

    def stiffness_bound_margin(self, normal_n: np.ndarray) -> np.ndarray:
        """Per tyre, the step's stiffness bound over the patch's stiffness at loads ``normal_n``
        (above 1: the stated compliance holds)."""
        r, dt = self.record, self.record["timestep_s"]
        k = r["spin_coefficient_m"] * np.asarray(normal_n, dtype=float) / r["compliance_rad"]
        return STIFFNESS_STEP_BOUND * r["inertia_kg_m2"] / (dt * dt * k)

    def step(self, tyre: int, twist: float, omega: float, normal_n: float,
             rolling_m_s: float = 0.0) -> tuple[float, float]:
        """The law for one tyre (:func:`patch_law`, the loop's): the twist after one step and
        the torque, for spin rate ``omega``, load ``normal_n`` and rolling speed ``rolling_m_s``."""
        r = self.record
        return patch_law(float(twist), float(omega), float(normal_n), float(r["spin_coefficient_m"][tyre]),
                         float(r["compliance_rad"]), float(r["damping_ratio"]), float(r["inertia_kg_m2"][tyre]),
                         float(r["timestep_s"]), float(rolling_m_s), float(r["relaxation_length_m"]))
