"""numba, configured once for the whole project: machine-independent code (DEVELOPERS: the same
seed gives the same numbers on any x86-64 machine).

Every module with compiled code imports ``njit`` from here, never from numba directly, so that
numba is told before its first compilation to generate for the generic x86-64 target (no
instructions that only some processors have, so no fused multiply-adds the next machine would
not make) and to keep IEEE arithmetic (no ``fastmath``, the default). ``NUMBA_CPU_NAME`` set by
the user wins; the cache (``cache=True``) is keyed by the target, so a generic build is reused.

The cache lives in ``.numba_cache/<digest>/`` beside the packages, the digest a hash of every
module with compiled code: numba checks only a function's own file before loading its cached
machine code, not the files of the compiled functions it calls, so an edit to a kernel (the
sonar's, say) would otherwise leave the inner loop running the old one from its cache. A new
digest compiles afresh (about a minute) and the other digests' folders are removed.
``NUMBA_CACHE_DIR`` set by the user wins.

Records: a compiled component keeps its parameters and state in one record, a numpy structured
scalar (:func:`new_record`) that ``@njit`` code reads and writes by field name; its Python class
is a view over it (:func:`record_property`), so that what the Python object says is what the
compiled code uses.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from pathlib import Path

TARGET_CPU = "generic"
ROOT = Path(__file__).resolve().parents[1]
COMPILED_PACKAGES = ("controllers", "twin")  # where the compiled modules live
CACHE_ROOT = ROOT / ".numba_cache"


def source_digest() -> str:
    """A hash of every module of COMPILED_PACKAGES that uses numba (its path and its text)."""
    digest = hashlib.sha256()
    for path in sorted(p for package in COMPILED_PACKAGES for p in (ROOT / package).rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text or b"njit" in text:
            digest.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + text)
    return digest.hexdigest()[:16]


def _cache_dir() -> str:
    here = CACHE_ROOT / source_digest()
    try:
        here.mkdir(parents=True, exist_ok=True)
        for other in CACHE_ROOT.iterdir():
            if other.is_dir() and other != here:
                shutil.rmtree(other, ignore_errors=True)
    except OSError:  # a read-only install: numba's own place
        return ""
    return str(here)


os.environ.setdefault("NUMBA_CPU_NAME", TARGET_CPU)
if "NUMBA_CACHE_DIR" not in os.environ and (cache := _cache_dir()):
    os.environ["NUMBA_CACHE_DIR"] = cache
if "numba" in sys.modules:  # imported before us: its configuration was already read
    from numba.core import config as _config

    if _config.CPU_NAME is None:
        _config.CPU_NAME, _config.CPU_FEATURES = TARGET_CPU, ""
    if os.environ.get("NUMBA_CACHE_DIR"):
        _config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

from numba import njit  # noqa: E402

import numpy as np  # noqa: E402


def new_record(dtype: np.dtype) -> np.void:
    """A zeroed record of ``dtype``: a structured scalar that is a view into its own one-element
    array, so that writes through it (from Python or from compiled code) are kept."""
    return np.zeros(1, dtype=dtype)[0]


def record_array(record: np.void) -> np.ndarray:
    """The one-element array a record of :func:`new_record` is a view into. Compiled code that is
    entered often (the twin's loop) takes its records so, and reads ``array[0]``: numba unboxes an
    array argument several times faster than a structured scalar."""
    array = record.base
    if not (isinstance(array, np.ndarray) and array.shape == (1,) and array.dtype == record.dtype):
        raise ValueError("not a record made by new_record")
    return array


def record_property(name: str, kind: type = float, doc: str = "", check=None) -> property:
    """A property over field ``name`` of the instance's ``record``, read as ``kind``; ``check``
    (value -> None, raising ValueError) is run on what is set."""

    def get(self):
        return kind(self.record[name])

    def set_(self, value) -> None:
        if check is not None:
            check(value)
        self.record[name] = value

    return property(get, set_, doc=doc or f"the record's {name!r}")


__all__ = ["njit", "TARGET_CPU", "new_record", "record_array", "record_property"]
