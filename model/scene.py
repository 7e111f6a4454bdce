"""Assembles arena + robot into one MuJoCo model, with the physics options and `home` keyframe."""

from __future__ import annotations

import contextlib
import math
import sys
import warnings
from dataclasses import dataclass, field

import mujoco
import numpy as np

from model.arenas import FLOOR_CLASS, Arena, FloorType, arena_spec, get_arena, get_floor
from model.description import RobotDescription
from model.geometry import yaw_quat
from model.mjcf import robot_spec, wheel_contact_solref
from model.params import DEFAULT_PARAMS, RobotParams
from model.robot import describe_robot

GRAVITY_M_S2 = 9.81
OFFSCREEN_WIDTH = 1280
OFFSCREEN_HEIGHT = 960


@dataclass
class Scene:
    """A compiled scene: the model, what it was built from, and the home keyframe's id.

    ``visuals`` says whether ``model`` holds the robot's visual geoms; the twin steps a scene
    without them (the same dynamics, bit for bit, for less of MuJoCo's kinematics: issue 26),
    and renders :attr:`render_model`."""

    model: mujoco.MjModel
    spec: mujoco.MjSpec
    params: RobotParams
    description: RobotDescription
    arena: Arena
    floor: FloorType
    visuals: bool = True
    _render_model: mujoco.MjModel | None = field(default=None, repr=False, compare=False)

    @property
    def render_model(self) -> mujoco.MjModel:
        """The scene with the robot's visual geoms: :attr:`model` where it holds them, else the
        same scene built with them (once), whose bodies, joints and ``qpos`` are the model's."""
        if self.visuals:
            return self.model
        if self._render_model is None:
            self._render_model = load_scene(self.arena, self.floor, self.params, self.description).model
        return self._render_model

    def render_data(self, data: mujoco.MjData) -> mujoco.MjData:
        """``data``'s state (joints, mocap bodies) in a data of :attr:`render_model`, its poses
        computed: ``data`` itself where the model holds the visuals."""
        model = self.render_model
        if model is self.model:
            return data
        shown = mujoco.MjData(model)
        shown.qpos[:], shown.qvel[:] = data.qpos, data.qvel
        shown.mocap_pos[:], shown.mocap_quat[:] = data.mocap_pos, data.mocap_quat
        mujoco.mj_forward(model, shown)
        return shown

    def to_xml(self) -> str:
        """The whole scene as one self-contained MJCF document."""
        with _quiet_empty_prefix_warning():
            return self.spec.to_xml()

    def make_data(self, keyframe: str = "home") -> mujoco.MjData:
        data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, data, self.model.key(keyframe).id)
        mujoco.mj_forward(self.model, data)
        return data


def set_options(spec: mujoco.MjSpec, params: RobotParams) -> None:
    """The physics options, one place for the scenes and the exported robot file: the
    feasibility study's implicitfast, Newton, elliptic cones, 1.024 ms (issue 2).

    MuJoCo's constraint islands are off: the robot is one kinematic tree, so its constraints make
    one island at most, and finding it is work for nothing (0.3 us of a step's 18, the same
    numbers bit for bit; benchmarks/step_cost.py, issue 26)."""
    opt = spec.option
    opt.timestep = params.simulation.timestep_s
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.iterations = 50
    opt.ls_iterations = 20
    opt.impratio = params.simulation.contact_impratio
    opt.noslip_iterations = params.simulation.noslip_iterations
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ISLAND
    spec.visual.global_.offwidth = OFFSCREEN_WIDTH
    spec.visual.global_.offheight = OFFSCREEN_HEIGHT
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.stat.extent = 1.0
    spec.stat.center = [0.0, 0.0, 0.15]


_EMPTY_PREFIX = "Attaching a spec with an empty prefix"


@contextlib.contextmanager
def _quiet_empty_prefix_warning():
    """Silence only MuJoCo's note that an empty attach prefix may hinder saving: the robot keeps
    its plain names (``chassis``, ``steer_1``) on purpose, and saving is tested. Every other
    MuJoCo warning still reaches stderr."""
    previous = mujoco.get_mju_user_warning()

    def handler(message: str) -> None:
        if _EMPTY_PREFIX in message:
            return
        if previous is not None:
            previous(message)
        else:
            print(f"WARNING: {message}", file=sys.stderr)

    mujoco.set_mju_user_warning(handler)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=_EMPTY_PREFIX)
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


def static_wheel_load_n(params: RobotParams) -> float:
    """Each drive wheel's share of the weight once the odometry spring takes its preload."""
    weight = params.chassis.total_mass_kg * GRAVITY_M_S2
    return (weight - params.odometry.spring_preload_n) / 3.0


def spin_friction_torque_nm(params: RobotParams, floor: FloorType) -> float:
    """Coulomb torque resisting a drive wheel's steering on ``floor``: spin coefficient x load."""
    return floor.friction[1] * static_wheel_load_n(params)


def apply_spin_friction(spec: mujoco.MjSpec, params: RobotParams, floor: FloorType) -> None:
    """The tyres' scrub resistance to steering, where ``params.simulation.spin_resistance`` puts it.

    ``"patch"`` (the model): no friction about the normal at the floor (its condim 3, its
    torsional coefficient MuJoCo's minimum); a contact sensor per tyre gives the compiled loop's
    contact-patch model (twin/tyre_patch.py) that tyre's normal force, and the patch's torque
    acts on the wheel with its reaction on the floor. The steering shafts keep their bearings'
    friction (``SteeringParams.shaft_bearing_friction_nm``).

    ``"contact"``: the floor's spin coefficient as MuJoCo's torsional friction at every contact of
    a floor-class geom (condim 4, or 6 with rolling resistance); the shafts keep their bearings'
    friction. MuJoCo's convex contact model separates a spinning tyre from the floor (by
    mu_spin x omega x the friction's time constant), so the tyres hop while they steer.

    ``"shafts"`` (the earlier model, the drift budget's comparison): Coulomb friction on the
    steering shafts at the static wheel load, inside the robot, so it cannot turn the frame
    against the floor nor follow load transfer. Issue 24's feasibility study compares the three
    (benchmarks/spin_contact_study.py).
    """
    place = params.simulation.spin_resistance
    if place == "contact":
        _spin_friction_at_the_contacts(spec, floor)
    if place == "patch":
        _tyre_normal_sensors(spec)
    if place == "shafts":
        wheel = spin_friction_torque_nm(params, floor)
        limits = [wheel] * 3 + [floor.friction[1] * params.odometry.spring_preload_n]
    else:
        limits = [params.steering.shaft_bearing_friction_nm] * 4
    # as stiff as the contacts: MuJoCo's default (0.02 s) lets a Coulomb joint creep well below its limit
    solref = [params.simulation.wheel_contact_solref_timeconst_steps * params.simulation.timestep_s, 1.0]
    for name, limit in zip(STEERING_SHAFTS, limits):
        joint = spec.joint(name)
        joint.frictionloss = limit
        joint.solref_friction = solref


STEERING_SHAFTS = ("steer_1", "steer_2", "steer_3", "odometry_steer")  # the joints the steering turns


def standalone_params(params: RobotParams) -> RobotParams:
    """``params`` for the model as bare MuJoCo steps it, without the twin's compiled loop (an
    exported file, a test rig of the mechanism): the contact-patch spin model is part of that
    loop, so without it the same torque goes on the steering shafts (``"shafts"``), and the
    wheels still meet the floor's resistance to steering."""
    if params.simulation.spin_resistance != "patch":
        return params
    return params.with_changes(simulation={"spin_resistance": "shafts"})


def _spin_friction_at_the_contacts(spec: mujoco.MjSpec, floor: FloorType) -> None:
    """Torsional (and rolling) friction on every floor-class geom: the floor decides each tyre
    contact's parameters (it has priority over the robot's geoms)."""
    for geom in spec.geoms:
        if geom.classname.name == FLOOR_CLASS:
            geom.condim = 6 if floor.friction[2] > 0 else 4
            geom.friction = list(floor.friction)


# The tyres of the contact-patch model: (contact geom, wheel body, the joint its spin about the
# vertical turns), the three drive wheels and the odometry wheel.
PATCH_TYRES = tuple((f"wheel_contact_{k}", f"wheel_{k}", f"steer_{k}") for k in range(1, 4)) + (
    ("odometry_contact", "odometry_wheel", "odometry_steer"),)


def tyre_normal_sensor(geom: str) -> str:
    """The name of the contact sensor that gives the net floor force on tyre ``geom`` (world frame)."""
    return f"{geom}_floor_force"


def _tyre_normal_sensors(spec: mujoco.MjSpec) -> None:
    """A contact sensor per tyre: the net force (world frame, data "force", reduce "netforce")
    between the tyre's geom and the floor."""
    force = 1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE)
    netforce = 3  # mjtConReduce's mjCONREDUCE_NETFORCE (the bindings export no enum for it)
    for geom, _, _ in PATCH_TYRES:
        spec.add_sensor(name=tyre_normal_sensor(geom), type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=geom,
                        reftype=mujoco.mjtObj.mjOBJ_GEOM, refname="floor", intprm=[force, netforce, 1])


def build_scene_spec(params: RobotParams, arena: Arena, floor: FloorType,
                     description: RobotDescription | None = None, visuals: bool = True
                     ) -> tuple[mujoco.MjSpec, RobotDescription]:
    """The uncompiled scene: the arena with the robot attached at the arena's start pose
    (``visuals=False``: without the robot's visual geoms, :func:`model.mjcf.robot_spec`)."""
    description = description or describe_robot(params)
    scene = arena_spec(arena, floor, wheel_contact_solref(params), list(params.simulation.wheel_contact_solimp))
    set_options(scene, params)
    robot = robot_spec(description, params, visuals)
    x, y, _ = arena.start_pose
    frame = scene.worldbody.add_frame(name="robot_mount", pos=[x, y, 0.0])
    with _quiet_empty_prefix_warning():
        scene.attach(robot, frame=frame, prefix="")
    apply_spin_friction(scene, params, floor)
    return scene, description


def home_qpos(model: mujoco.MjModel, description: RobotDescription, arena: Arena) -> np.ndarray:
    """qpos of the `home` keyframe: robot at the arena's start pose, wheels at their fitted
    misalignment, every other joint at zero."""
    qpos = model.qpos0.copy()
    root = model.joint("root").qposadr[0]
    x, y, yaw = arena.start_pose
    qpos[root:root + 3] = [x, y, 0.0]
    qpos[root + 3:root + 7] = yaw_quat(yaw)
    for joint, value in description.home_qpos.items():
        qpos[model.joint(joint).qposadr[0]] = value
    return qpos


def load_scene(arena: str | Arena = "open", floor: str | FloorType = "tile",
               params: RobotParams = DEFAULT_PARAMS, description: RobotDescription | None = None,
               visuals: bool = True) -> Scene:
    """Build and compile a scene by arena and floor name (raises UnknownNameError on a bad name);
    ``description``, the robot's, if not the one ``params`` describes (a study's variant);
    ``visuals=False``: the model to step, without the robot's visual geoms (:class:`Scene`)."""
    arena_obj = get_arena(arena) if isinstance(arena, str) else arena
    floor_obj = get_floor(floor) if isinstance(floor, str) else floor
    spec, description = build_scene_spec(params, arena_obj, floor_obj, description, visuals)
    model = _compile(spec)
    spec.add_key(name="home", qpos=home_qpos(model, description, arena_obj).tolist())
    model = _compile(spec)
    return Scene(model, spec, params, description, arena_obj, floor_obj, visuals)


def _compile(spec: mujoco.MjSpec) -> mujoco.MjModel:
    with _quiet_empty_prefix_warning():
        return spec.compile()


def chassis_yaw(data: mujoco.MjData, model: mujoco.MjModel, root_qpos_address: int | None = None) -> float:
    """Yaw (rad) of the chassis in the world, from its free joint (whose qpos address a caller
    that asks often may give, found once)."""
    adr = model.joint("root").qposadr[0] if root_qpos_address is None else root_qpos_address
    w, x, y, z = data.qpos[adr + 3:adr + 7]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
