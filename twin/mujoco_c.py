"""libmujoco's C functions for compiled (numba) code: ``mj_step`` and ``mj_multiRay``, resolved
by name from the library the mujoco package ships, so that compiled loops call MuJoCo with no
Python between and are cached like any other numba function. Pointers are passed as addresses
(``MjModel._address``, ``MjData._address``, ``array.ctypes.data``)."""

from __future__ import annotations

import glob
import os

import llvmlite.binding as llvm
import mujoco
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
# void mj_multiRay(m, d, const mjtNum pnt[3], const mjtNum* vec, const mjtByte* geomgroup, mjtBool flg_static,
#                  int bodyexclude, int* geomid, mjtNum* dist, mjtNum* normal, int nray, mjtNum cutoff)
mj_multi_ray = types.ExternalFunction("mj_multiRay", types.void(
    types.voidptr, types.voidptr, types.voidptr, types.voidptr, types.voidptr, types.uint8, types.int32,
    types.voidptr, types.voidptr, types.voidptr, types.int32, types.float64))
