"""Writes the generated model files: the robot's MJCF, one scene per arena, and the URDF.

As in MuJoCo Menagerie, ``robot.xml`` loads and steps on its own (the twin's options and the
floor's steering friction inside it), and each scene file is its arena with
``<include file="robot.xml"/>`` and a ``home`` keyframe placing the robot at the arena's start
(without it the robot sits at the origin)."""

from __future__ import annotations

from pathlib import Path

from model.arenas import ARENAS, get_floor
from model.mjcf import robot_spec
from model.params import DEFAULT_PARAMS, RobotParams
from model.robot import describe_robot
from model.scene import apply_spin_friction, arena_spec, home_qpos, load_scene, set_options, wheel_contact_solref
from model.urdf import robot_urdf


def export_model(out_dir: Path, params: RobotParams = DEFAULT_PARAMS, floor: str = "tile") -> list[Path]:
    """Write ``robot.xml``, ``scene.xml`` (open floor), ``scene_<arena>.xml`` and ``robot.urdf``.
    Every file is made before any is written (a bad floor or parameter writes nothing), and each
    is written through a temporary file, removed if its replacement fails."""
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
    """An arena's file including ``robot.xml``, with the ``home`` keyframe of the compiled scene."""
    scene = load_scene(arena, floor, params)
    spec = arena_spec(scene.arena, scene.floor, wheel_contact_solref(params), list(params.simulation.wheel_contact_solimp))
    xml = spec.to_xml()
    head = xml.index(">", xml.index("<mujoco")) + 1
    home = " ".join(f"{v:.17g}" for v in home_qpos(scene.model, scene.description, scene.arena))
    return (xml[:head] + '\n  <include file="robot.xml"/>\n' + xml[head:].replace(
        "</mujoco>", f'  <keyframe>\n    <key name="home" qpos="{home}"/>\n  </keyframe>\n</mujoco>'))
