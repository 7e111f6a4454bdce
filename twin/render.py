"""Off-screen rendering of a scene to a PNG (headless: MuJoCo's GL backend is chosen in ``model/gl.py``)."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from model import gl
from model.checks import whole_number
from model.scene import Scene

VIEWS = ("robot", "arena")


def render_frame(scene: Scene, data: mujoco.MjData | None = None, width: int = 960, height: int = 720,
                 view: str = "robot") -> np.ndarray:
    """An RGB image (height x width x 3, uint8) of the scene at ``data`` (default: `home`), with
    the robot's visual geoms (the scene's :attr:`~model.scene.Scene.render_model`).

    ``robot`` frames the whole robot from three-quarters above; ``arena`` shows the arena
    from above at an angle with the robot in it.
    """
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; known views: {', '.join(VIEWS)}")
    if gl.GL_PROBLEM is not None:
        raise RenderError(gl.GL_PROBLEM)
    for name, size in (("width", width), ("height", height)):
        if not whole_number(size) or size < 1:
            raise ValueError(f"image {name} must be a whole number of pixels, at least 1, got {size!r}")
    model = scene.render_model  # with the robot's visual geoms, which a stepped scene leaves out
    if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
        raise ValueError(f"image size at most {model.vis.global_.offwidth}x{model.vis.global_.offheight}")
    data = scene.render_data(data if data is not None else scene.make_data())
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    chassis = data.xpos[model.body("chassis").id]
    if view == "robot":
        camera.lookat[:] = chassis + np.array([0.0, 0.0, 0.15])
        camera.distance, camera.azimuth, camera.elevation = 1.05, 215.0, -28.0
    else:
        extent = max(scene.arena.extent_m)
        camera.lookat[:] = [0.0, 0.0, 0.0]
        camera.distance, camera.azimuth, camera.elevation = 1.25 * extent, 240.0, -55.0
    option = mujoco.MjvOption()
    option.geomgroup[:] = [1, 1, 1, 0, 0, 0]  # world, arena, visual geoms; no collision geoms
    try:
        with warnings.catch_warnings():  # a failing backend's own warnings: the error below says it
            warnings.simplefilter("ignore")
            with mujoco.Renderer(model, height, width) as renderer:
                renderer.update_scene(data, camera=camera, scene_option=option)
                return renderer.render().copy()
    except Exception as error:  # no OpenGL: a missing EGL/OSMesa library or display
        late = gl.late_import_problem()
        if late is not None:
            raise RenderError(late) from error
        raise RenderError(f"off-screen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}: "
                          f"{str(error).strip().splitlines()[-1] if str(error).strip() else type(error).__name__}") \
            from error


class RenderError(RuntimeError):
    """Rendering cannot run here (the message says why, in one line)."""


def save_png(image: np.ndarray, path: Path) -> Path:
    if path.suffix.lower() != ".png":
        raise ValueError(f"the image file must end in .png, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)
    return path
