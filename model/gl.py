"""MuJoCo's OpenGL backend, chosen before anything of the project imports mujoco.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, to pick the platform its
off-screen ``Renderer`` will use. The model layer is the lowest layer that imports mujoco, so
``model/__init__.py`` runs this module first: whichever part of the project a user imports
(``twin``, ``envs.gym``, ``model.scene``), the backend is chosen before mujoco loads, and
rendering works without the user setting anything.

The choice: the user's own ``MUJOCO_GL`` when it is one MuJoCo knows on this system; Mesa's
EGL (off-screen, no display needed) when it is unset. A value MuJoCo does not know would make
``import mujoco`` itself fail (every command, ``twin --help`` too), so it is replaced by
``disable`` and :data:`GL_PROBLEM` says why: only rendering refuses to run
(``twin/render.py``). If mujoco was imported before the project (by the user's own code) the
variable can no longer take effect; :func:`late_import_problem` words that for the renderer.
"""

from __future__ import annotations

import os
import platform
import sys

DEFAULT_BACKEND = "egl"  # Mesa's EGL renders off-screen without a display (README: the system's Mesa/EGL)
KNOWN_BACKENDS = {"Linux": ("egl", "osmesa", "glfw", "glx"), "Darwin": ("glfw", "cgl"),
                  "Windows": ("glfw", "wgl")}.get(platform.system(), ("glfw",))
_OFF = ("disable", "disabled", "off", "false", "0")
_ON = ("enable", "enabled", "on", "true", "1", "")

_MUJOCO_WAS_IMPORTED_FIRST = "mujoco" in sys.modules
GL_PROBLEM: str | None = None
"""Why rendering cannot run here (an unknown ``MUJOCO_GL``), or None."""

if not _MUJOCO_WAS_IMPORTED_FIRST:
    _chosen = os.environ.setdefault("MUJOCO_GL", DEFAULT_BACKEND).lower().strip()
    if _chosen not in KNOWN_BACKENDS + _OFF + _ON:
        GL_PROBLEM = (f"MUJOCO_GL={os.environ['MUJOCO_GL']!r} is not a rendering backend MuJoCo knows here "
                      f"(one of {', '.join(KNOWN_BACKENDS)}); set it to one of those to render")
        os.environ["MUJOCO_GL"] = "disable"


def late_import_problem() -> str | None:
    """Why rendering failed when mujoco was imported before the project with ``MUJOCO_GL``
    unset (MuJoCo then chose a windowed backend, which needs a display), else None."""
    if _MUJOCO_WAS_IMPORTED_FIRST and not os.environ.get("MUJOCO_GL"):
        return ("mujoco was imported before the twin with MUJOCO_GL unset; set MUJOCO_GL=egl before "
                "importing mujoco (or import the twin first) to render off-screen")
    return None
