"""numba, configured once for the whole project: machine-independent code (DEVELOPERS: the same
seed gives the same numbers on any x86-64 machine).

Every module with compiled code imports ``njit`` from here, never from numba directly, so that
numba is told before its first compilation to generate for the generic x86-64 target (no
instructions that only some processors have, so no fused multiply-adds the next machine would
not make) and to keep IEEE arithmetic (no ``fastmath``, the default). ``NUMBA_CPU_NAME`` set by
the user wins; the cache (``cache=True``) is keyed by the target, so a generic build is reused.
"""

from __future__ import annotations

import os
import sys

TARGET_CPU = "generic"

os.environ.setdefault("NUMBA_CPU_NAME", TARGET_CPU)
if "numba" in sys.modules:  # imported before us: its configuration was already read
    from numba.core import config as _config

    if _config.CPU_NAME is None:
        _config.CPU_NAME, _config.CPU_FEATURES = TARGET_CPU, ""

from numba import njit  # noqa: E402

__all__ = ["njit", "TARGET_CPU"]
