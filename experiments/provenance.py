"""Where a result came from: the code (package version, git commit), the libraries, the machine."""

from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path

LIBRARIES = ("mujoco", "numpy", "numba", "rerun-sdk", "scipy", "control")
REPOSITORY = Path(__file__).resolve().parent.parent


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def git_commit() -> tuple[str | None, bool | None]:
    """The checkout's commit and whether its tracked files differ from it (None, None: no git)."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPOSITORY, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPOSITORY,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip() != ""
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit or None, dirty


def provenance() -> dict:
    """The code, the libraries and the machine, as JSON types."""
    commit, dirty = git_commit()
    return {"package_version": _version("durham-synchro-twin"), "git_commit": commit, "git_dirty": dirty,
            "versions": {name: _version(name) for name in LIBRARIES},
            "python": platform.python_version(),
            "machine": {"system": platform.system(), "machine": platform.machine(), "processor": platform.processor(),
                        "node": platform.node()}}
