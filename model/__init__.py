"""The model layer: the robot's parameter set, the thesis's figures, the MJCF robot, arenas,
floors and the URDF (model card: ``model/README.md``).

It is the lowest layer that imports mujoco, so it chooses MuJoCo's OpenGL backend first
(``model/gl.py``): rendering works whichever part of the project is imported first.
"""

from model import gl as _gl  # noqa: F401  (MUJOCO_GL before mujoco is imported anywhere in the project)
