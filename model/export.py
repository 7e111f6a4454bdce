"""Writes the generated model files: the robot's MJCF, one scene per arena, and the URDF."""

from __future__ import annotations

from pathlib import Path

from model.arenas import ARENAS, get_floor
from model.mjcf import robot_spec
from model.params import DEFAULT_PARAMS, RobotParams
from model.robot import describe_robot
from model.scene import load_scene, set_options
from model.urdf import robot_urdf


def export_model(out_dir: Path, params: RobotParams = DEFAULT_PARAMS, floor: str = "tile") -> list[Path]:
    """Write ``robot.xml``, ``scene.xml`` (open floor), ``scene_<arena>.xml`` and ``robot.urdf``.
    Every file is made before any is written (a bad floor or parameter writes nothing), and each
    is written through a temporary file, removed if its replacement fails."""
    get_floor(floor)
    description = describe_robot(params)
    robot = robot_spec(description, params)
    set_options(robot, params)  # robot.xml loads and steps on its own at the twin's step (Menagerie's habit)
    files = {"robot.xml": robot.to_xml()}
    for name in ARENAS:
        files["scene.xml" if name == "open" else f"scene_{name.replace('-', '_')}.xml"] = \
            load_scene(name, floor, params).to_xml()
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
