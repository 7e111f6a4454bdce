"""The twin runtime and its command line (`twin`)."""

import os
import platform

# Off-screen rendering without a display: Mesa's EGL unless the user chose otherwise. Must be
# set before mujoco is imported anywhere. A value MuJoCo does not know would make `import mujoco`
# itself fail (every command, `twin --help` too): then rendering is switched off and
# GL_PROBLEM says why; only rendering refuses to run (twin/render.py).
_KNOWN_GL = {"Linux": ("egl", "osmesa", "glfw", "glx"), "Darwin": ("glfw", "cgl"),
             "Windows": ("glfw", "wgl")}.get(platform.system(), ("glfw",))
_OFF_GL = ("disable", "disabled", "off", "false", "0")
GL_PROBLEM: str | None = None
_gl = os.environ.setdefault("MUJOCO_GL", "egl").lower().strip()
if _gl not in _KNOWN_GL + _OFF_GL + ("enable", "enabled", "on", "true", "1", ""):
    GL_PROBLEM = (f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not a rendering backend MuJoCo knows here "
                  f"(one of {', '.join(_KNOWN_GL)}); set it to one of those to render")
    os.environ["MUJOCO_GL"] = "disable"
