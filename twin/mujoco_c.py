"""libmujoco's C function for compiled (numba) code: ``mj_step``, resolved by name from the
library the mujoco package ships, so that compiled loops call MuJoCo with no Python between and
are cached like any other numba function. Pointers are passed as addresses
(``MjModel._address``, ``MjData._address``, ``array.ctypes.data``), gathered with the arrays the
compiled code reads in :class:`MjViews`."""

from __future__ import annotations

import glob
import os
from typing import NamedTuple

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import types


def libmujoco_path() -> str:
    """The shared library beside the mujoco package (the one its bindings loaded)."""
    folder = os.path.dirname(mujoco.__file__)
    patterns = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
    found = sorted(path for pattern in patterns for path in glob.glob(os.path.join(folder, pattern)))
    if not found:
        raise ImportError(f"libmujoco not found beside the mujoco package in {folder}")
    return found[0]


llvm.load_library_permanently(libmujoco_path())

# void mj_step(const mjModel* m, mjData* d)
mj_step = types.ExternalFunction("mj_step", types.void(types.voidptr, types.voidptr))


class MjViews(NamedTuple):
    """The model and data for compiled code: their addresses (for ``mj_step``) and the bindings' views of the arrays the twin reads and writes."""

    model_address: int
    data_address: int
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    sensordata: np.ndarray
    warnings: np.ndarray  # the warning counters (data.warning.number)
    site_xpos: np.ndarray
    site_xmat: np.ndarray
    xmat: np.ndarray  # the bodies' orientations
    xfrc_applied: np.ndarray  # the forces and torques applied to the bodies (world frame)


def mj_views(model: mujoco.MjModel, data: mujoco.MjData) -> MjViews:
    """:class:`MjViews` of ``model`` and ``data`` (views: made once, valid while ``data`` lives)."""
    return MjViews(model._address, data._address, data.qpos, data.qvel, data.ctrl, data.sensordata,
                   data.warning.number, data.site_xpos, data.site_xmat, data.xmat, data.xfrc_applied)
