"""Writes the generated model files: the robot's MJCF, one scene per arena, and the URDF.

As in MuJoCo Menagerie, ``robot.xml`` loads and steps on its own (the twin's options and the
floor's steering friction inside it), and each scene file is its arena with
``<include file="robot.xml"/>`` and a ``home`` keyframe.

An included robot sits where ``robot.xml`` puts it, at the origin, so each scene file places its
arena in the robot's start frame instead: the arena is moved (and turned) so that the arena's start
pose is the origin. The files are for bare MuJoCo, which does not run the twin's compiled
loop and so not its tyres' contact patches: they carry the floor's spin resistance as friction
on the steering shafts instead (:func:`model.scene.standalone_params`). ``MjData`` made from the file then starts at the start pose, clear of the arena
(Menagerie's test steps a scene from its default pose, not from a keyframe). The scene's world is
therefore the start frame, not the arena-centred frame of the twin (``Twin.truth``): a point
``p`` of the twin's arena is at ``R(-yaw) (p - start)`` in the file. The only difference between
the default pose and ``home`` is the belts' as-built misalignment of wheels 2 and 3 (spec
robot.md; 0.24 and 0.48 degrees), which the keyframe carries: a hinge's default angle is its
reference angle, and moving the reference would change what every steering angle means."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from model.arenas import ARENAS, Arena, get_floor
from model.geometry import quat_mul, yaw_quat
from model.mjcf import robot_spec
from model.params import DEFAULT_PARAMS, RobotParams
from model.robot import describe_robot
from model.scene import (apply_spin_friction, arena_spec, home_qpos, load_scene, set_options, standalone_params,
                         wheel_contact_solref)
from model.urdf import robot_urdf


def export_model(out_dir: Path, params: RobotParams = DEFAULT_PARAMS, floor: str = "tile") -> list[Path]:
    """Write ``robot.xml``, ``scene.xml`` (open floor), ``scene_<arena>.xml`` and ``robot.urdf``.
    Every file is made before any is written (a bad floor or parameter writes nothing), and each
    is written through a temporary file, removed if its replacement fails."""
    params = standalone_params(params)
    floor_type = get_floor(floor)
    description = describe_robot(params)
    robot = robot_spec(description, params)
    set_options(robot, params)  # robot.xml loads and steps on its own at the twin's step (Menagerie's habit)
    apply_spin_friction(robot, params, floor_type)
    files = {"robot.xml": robot.to_xml()}
    for name in ARENAS:
        files["scene.xml" if name == "open" else f"scene_{name.replace('-', '_')}.xml"] = \
            scene_xml(name, floor, params)
    files["robot.urdf"] = robot_urdf(description)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, text in files.items():
        path = out_dir / name
        tmp = path.with_suffix(path.suffix + ".tmp")
        try:
            tmp.write_text(text)
            tmp.replace(path)
        finally:
            tmp.unlink(missing_ok=True)
        written.append(path)
    return written


def scene_xml(arena: str, floor: str, params: RobotParams = DEFAULT_PARAMS) -> str:
    """An arena's file including ``robot.xml``, in the robot's start frame, with the ``home``
    keyframe of the compiled scene (the twin's home, moved into that frame)."""
    scene = load_scene(arena, floor, params)
    spec = arena_spec(scene.arena, scene.floor, wheel_contact_solref(params), list(params.simulation.wheel_contact_solimp))
    _move_into_start_frame(spec, scene.arena)
    xml = spec.to_xml()
    head = xml.index(">", xml.index("<mujoco")) + 1
    home = home_qpos(scene.model, scene.description, scene.arena)
    root = scene.model.joint("root").qposadr[0]
    home[root:root + 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    text = " ".join(f"{v:.17g}" for v in home)
    return (xml[:head] + '\n  <include file="robot.xml"/>\n' + xml[head:].replace(
        "</mujoco>", f'  <keyframe>\n    <key name="home" qpos="{text}"/>\n  </keyframe>\n</mujoco>'))


def _move_into_start_frame(spec: mujoco.MjSpec, arena: Arena) -> None:
    """Move every geom and light of the arena so that its start pose becomes the origin."""
    x, y, yaw = arena.start_pose
    cos, sin = math.cos(-yaw), math.sin(-yaw)

    def turned(vx: float, vy: float) -> tuple[float, float]:
        return cos * vx - sin * vy, sin * vx + cos * vy

    for element in list(spec.worldbody.geoms) + list(spec.worldbody.lights):
        px, py, pz = (float(v) for v in element.pos)
        element.pos = [*turned(px - x, py - y), pz]
    for geom in spec.worldbody.geoms:
        geom.quat = list(quat_mul(yaw_quat(-yaw), tuple(float(v) for v in geom.quat)))
    for light in spec.worldbody.lights:
        dx, dy, dz = (float(v) for v in light.dir)
        light.dir = np.array([*turned(dx, dy), dz])
