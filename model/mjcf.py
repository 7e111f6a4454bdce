"""Writes a :class:`model.description.RobotDescription` into a MuJoCo :class:`mujoco.MjSpec`.

Geoms go into two default classes after MuJoCo Menagerie: ``visual`` (group 2, no contacts)
and ``collision`` (group 3). The robot's collision geoms only touch the arena (their conaffinity
0, the arena's contype 0), so the mechanism never collides with itself; and each arena surface
meets only the robot geoms that can reach it (the contact bits below, issue 26): the floor's plane
the tyres, a room's walls and large round objects the bumper ring, everything else every
collision geom. MuJoCo then tests no pair that cannot touch, for the same contacts
(``tests/test_collision_filter.py``). Each geom's user data holds its acoustic roughness for the
sonar model.

``visuals=False`` leaves the visual geoms out: they carry no mass (the bodies' inertials are
explicit) and touch nothing, so the model steps exactly as the full one, without the kinematics
of geoms only a renderer needs (the twin's stepped model; issue 26, ``tests/test_scenes.py``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from model.description import Body, Geom, RobotDescription
from model.params import RobotParams

VISUAL_GROUP = 2
COLLISION_GROUP = 3
# Contact bits (MuJoCo's contype on the robot, conaffinity on the arena): which robot geoms an
# arena surface can meet. With the tyres on the floor every other collision geom is at least 15 mm
# above it (the robot would have to tip by about 17 degrees for a battery to touch), so the
# floor's plane meets only the tyres. A wall whose ends are buried in other walls (a room's) and a
# round object of large radius meet only the bumper ring: every other part lies inside the ring in
# every direction by more than such a surface can reach between two bumpers (model/arenas.py
# SHIELDED_MIN_RADIUS_M). Any other surface (an edge that can reach into a gap between the bumpers,
# a bump on the floor) meets every collision geom.
TYRE_CONTACT = 1
BUMPER_CONTACT = 2
HULL_CONTACT = 4
USER_GEOM_ROUGHNESS = 0  # index into geom user data: acoustic roughness (m)
N_USER_GEOM = 1

_SHAPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}
_JOINTS = {
    "hinge": mujoco.mjtJoint.mjJNT_HINGE,
    "slide": mujoco.mjtJoint.mjJNT_SLIDE,
    "free": mujoco.mjtJoint.mjJNT_FREE,
}


def coupling_solref(params: RobotParams) -> list[float]:
    """Time constant and damping ratio of the belt and planetary equality constraints."""
    return [params.simulation.coupling_timeconst_steps * params.simulation.timestep_s, 1.0]


def wheel_contact_solref(params: RobotParams) -> list[float]:
    return [params.simulation.wheel_contact_solref_timeconst_steps * params.simulation.timestep_s, 1.0]


def _add_defaults(spec: mujoco.MjSpec, params: RobotParams) -> None:
    visual = spec.add_default("visual", spec.default)
    visual.geom.contype = 0
    visual.geom.conaffinity = 0
    visual.geom.group = VISUAL_GROUP
    visual.geom.density = 0.0
    collision = spec.add_default("collision", spec.default)
    collision.geom.contype = HULL_CONTACT
    collision.geom.conaffinity = 0
    collision.geom.group = COLLISION_GROUP
    collision.geom.density = 0.0
    collision.geom.rgba = [0.5, 0.6, 0.9, 0.4]
    bumper = spec.add_default("bumper", collision)
    bumper.geom.contype = BUMPER_CONTACT | HULL_CONTACT
    wheel = spec.add_default("wheel", collision)
    wheel.geom.contype = TYRE_CONTACT | HULL_CONTACT
    wheel.geom.condim = 4
    wheel.geom.solref = wheel_contact_solref(params)
    wheel.geom.solimp = list(params.simulation.wheel_contact_solimp)


def _add_geom(spec: mujoco.MjSpec, body: mujoco.MjsBody, geom: Geom, visuals: bool) -> None:
    common = dict(type=_SHAPES[geom.shape], size=list(geom.size) + [0.0] * (3 - len(geom.size)), pos=list(geom.pos),
                  quat=list(geom.quat), userdata=[geom.roughness_m])
    if visuals and geom.kind in ("visual", "both"):
        body.add_geom(default=spec.find_default("visual"), name=f"{geom.name}_visual" if geom.kind == "both" else geom.name,
                      rgba=list(geom.rgba), **common)
    if geom.kind in ("collision", "both"):
        body.add_geom(default=spec.find_default(geom.collision_class), name=geom.name, **common)


def _add_body(spec: mujoco.MjSpec, parent: mujoco.MjsBody, body: Body, params: RobotParams, visuals: bool) -> None:
    mb = parent.add_body(name=body.name, pos=list(body.pos))
    mp = body.mass_properties
    mb.explicitinertial = True
    mb.mass = mp.mass
    mb.ipos = list(mp.com)
    mb.fullinertia = list(mp.full_inertia)
    j = body.joint
    if j is not None:
        if j.type == "free":
            mb.add_freejoint(name=j.name)
        else:
            mj = mb.add_joint(name=j.name, type=_JOINTS[j.type], axis=list(j.axis))
            mj.damping[0] = j.damping
            mj.stiffness[0] = j.stiffness
            mj.springref = j.springref
            mj.armature = j.armature
            mj.frictionloss = j.frictionloss
            if j.frictionloss > 0:  # a Coulomb joint as stiff as the constraints (MuJoCo's default creeps)
                mj.solref_friction = coupling_solref(params)
            if j.range is not None:
                mj.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                mj.range = list(j.range)
            else:
                mj.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    for geom in body.geoms:
        if geom.kind != "inertia":
            _add_geom(spec, mb, geom, visuals)
    for site in body.sites:
        mb.add_site(name=site.name, type=_SHAPES[site.shape], size=list(site.size) + [0.0] * (3 - len(site.size)),
                    pos=list(site.pos), quat=list(site.quat), rgba=list(site.rgba), group=4)
    for child in body.children:
        _add_body(spec, mb, child, params, visuals)


def robot_spec(description: RobotDescription, params: RobotParams, visuals: bool = True) -> mujoco.MjSpec:
    """The robot alone (no floor), named ``durham_synchro_robot``, ready to attach to an arena
    (``visuals=False``: without its visual geoms, module docstring)."""
    spec = mujoco.MjSpec()
    spec.modelname = "durham_synchro_robot"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.nuser_geom = N_USER_GEOM
    _add_defaults(spec, params)
    _add_body(spec, spec.worldbody, description.root, params, visuals)

    solref = coupling_solref(params)
    for tendon in description.tendons:
        t = spec.add_tendon(name=tendon.name)
        for joint, coef in tendon.coefficients:
            t.wrap_joint(joint, coef)
        t.stiffness[0] = tendon.stiffness
        t.damping[0] = tendon.damping
        t.springlength = [tendon.springlength - tendon.deadband, tendon.springlength + tendon.deadband]
    for c in description.tendon_constraints:
        spec.add_equality(name=c.name, type=mujoco.mjtEq.mjEQ_TENDON, name1=c.tendon, objtype=mujoco.mjtObj.mjOBJ_TENDON,
                          solref=solref)
    for c in description.joint_couplings:
        data = np.zeros(12)
        data[1] = c.ratio
        spec.add_equality(name=c.name, type=mujoco.mjtEq.mjEQ_JOINT, name1=c.joint1, name2=c.joint2,
                          objtype=mujoco.mjtObj.mjOBJ_JOINT, data=data, solref=solref)
    for m in description.motors:
        a = spec.add_actuator(name=m.name, target=m.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_motor()
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrlrange = [-m.torque_limit_nm, m.torque_limit_nm]
    kinds = {
        "jointpos": (mujoco.mjtSensor.mjSENS_JOINTPOS, mujoco.mjtObj.mjOBJ_JOINT),
        "jointvel": (mujoco.mjtSensor.mjSENS_JOINTVEL, mujoco.mjtObj.mjOBJ_JOINT),
        "touch": (mujoco.mjtSensor.mjSENS_TOUCH, mujoco.mjtObj.mjOBJ_SITE),
        "magnetometer": (mujoco.mjtSensor.mjSENS_MAGNETOMETER, mujoco.mjtObj.mjOBJ_SITE),
    }
    for s in description.sensors:
        sensor_type, objtype = kinds[s.kind]
        spec.add_sensor(name=s.name, type=sensor_type, objtype=objtype, objname=s.target)
    return spec
