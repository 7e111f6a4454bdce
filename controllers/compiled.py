"""numba, configured once for the whole project: machine-independent code (DEVELOPERS: the same
seed gives the same numbers on any x86-64 machine).

Every module with compiled code imports ``njit`` from here, never from numba directly, so that
numba is told before its first compilation to generate for the generic x86-64 target (no
instructions that only some processors have, so no fused multiply-adds the next machine would
not make) and to keep IEEE arithmetic (no ``fastmath``, the default). ``NUMBA_CPU_NAME`` set by
the user wins; the cache (``cache=True``) is keyed by the target, so a generic build is reused.

The cache lives in the user's cache folder, ``$XDG_CACHE_HOME/durham-synchro-twin/numba/<digest>/``
(``~/.cache/...`` where XDG_CACHE_HOME is unset), never beside the packages, so an installed
package is never written to. The digest is a hash of every module with compiled code: numba
checks only a function's own file before loading its cached machine code, not the files of the
compiled functions it calls, so an edit to a kernel (the sonar's, say) would otherwise leave the
inner loop running the old one from its cache. A new digest compiles afresh (about a minute; one
line on stderr says so before it starts, and ``scripts/setup_env.sh`` does it once at set-up);
the cache keeps the KEPT_DIGESTS most recently used digests (several checkouts share it).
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
KEPT_DIGESTS = 4  # CHOSEN: a few checkouts or branches at once keep their compiled code
CACHE_WAS_COLD = False  # whether this process found no compiled code for this digest (twin/warmup.py)
COLD_CACHE_NOTE = "compiling the twin's numba kernels once for this version of the code (about a minute) ..."


def cache_root() -> Path:
    """The user's cache folder for the compiled code (XDG's base-directory convention)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "durham-synchro-twin" / "numba"


def source_digest() -> str:
    """A hash of every module of COMPILED_PACKAGES that uses numba (its path and its text)."""
    digest = hashlib.sha256()
    for path in sorted(p for package in COMPILED_PACKAGES for p in (ROOT / package).rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text or b"njit" in text:
            digest.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + text)
    return digest.hexdigest()[:16]


def _cache_dir() -> str:
    """This code's cache folder, made and marked as just used; older digests beyond
    KEPT_DIGESTS removed. Empty where the cache cannot be written (numba's own place then)."""
    root = cache_root()
    here = root / source_digest()
    try:
        cold = not any(here.rglob("*.nbi"))
        here.mkdir(parents=True, exist_ok=True)
        os.utime(here)
        others = sorted((p for p in root.iterdir() if p.is_dir() and p != here), key=lambda p: p.stat().st_mtime)
        for old in others[:max(0, len(others) - (KEPT_DIGESTS - 1))]:
            shutil.rmtree(old, ignore_errors=True)
    except OSError:
        return ""
    if cold:
        print(COLD_CACHE_NOTE, file=sys.stderr, flush=True)
    global CACHE_WAS_COLD
    CACHE_WAS_COLD = cold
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
