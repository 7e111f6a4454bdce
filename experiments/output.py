"""An experiment's output folder as a transaction (issue 18).

A run writes into a staging folder beside its output folder and moves it into place when it
ends, so a folder never mixes two runs. Every folder holds ``run.json``: what ran, the seed, when,
and how it ended (``complete``, ``failed``, ``interrupted``, with the simulated time it had
reached), so an unfinished folder never looks finished. A folder that holds another
experiment's results, or files that no run wrote, is refused unless the caller forces its
replacement.
"""

from __future__ import annotations

import datetime
import json
import os
import shutil
from pathlib import Path
from typing import Any

MARKER = "run.json"


class Interrupted(BaseException):
    """SIGINT or SIGTERM stopped a run (``signal_number`` says which); its folder is marked."""

    def __init__(self, signal_number: int, folder: Path | None = None, sim_time_s: float | None = None):
        super().__init__(signal_number)
        self.signal_number, self.folder, self.sim_time_s = signal_number, folder, sim_time_s


def raise_interrupted(number: int, frame) -> None:
    """A signal handler: SIGTERM becomes :class:`Interrupted`, so a run can finish cleanly."""
    raise Interrupted(number)


class OutputFolderError(ValueError):
    """The output folder cannot be used (the message names it and says why)."""


def now_utc() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write JSON through a temporary file replaced into place (removed if that fails)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        tmp.write_text(json.dumps(payload, indent=2, sort_keys=True, default=float) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def check_output_folder(out_dir: Path, experiment: str, force: bool) -> None:
    """Refuse a folder that is a file, holds another experiment's results or unknown files."""
    if str(out_dir) in ("", "."):
        raise OutputFolderError("the output folder must be named (got an empty name)")
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputFolderError(f"{out_dir} is a file, not a folder")
    if force or not out_dir.exists() or not any(out_dir.iterdir()):
        return
    marker = out_dir / MARKER
    if not marker.is_file():
        raise OutputFolderError(f"{out_dir} holds files that no run wrote (no {MARKER}); choose another folder or "
                                "--force to replace it")
    try:
        previous = json.loads(marker.read_text()).get("experiment")
    except (OSError, ValueError, AttributeError):
        previous = None
    if previous != experiment:
        raise OutputFolderError(f"{out_dir} holds the results of {previous!r}, not {experiment!r}; choose another "
                                "folder or --force to replace it")


class Staging:
    """The staging folder of one run of ``experiment`` into ``out_dir``."""

    def __init__(self, out_dir: Path, experiment: str, seed: int, quick: bool):
        self.out_dir = out_dir
        self.path = out_dir.parent / f".{out_dir.name}.staging-{os.getpid()}"
        try:
            out_dir.parent.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(self.path, ignore_errors=True)
            self.path.mkdir()
        except OSError as error:
            raise OutputFolderError(f"cannot write into {out_dir.parent}: {error.strerror}") from None
        self.run = {"experiment": experiment, "seed": seed, "quick": quick, "status": "running",
                    "started_utc": now_utc()}
        write_json_atomic(self.path / MARKER, self.run)

    def finish(self, status: str, **details: Any) -> Path:
        """Mark how the run ended and move the folder into place (replacing the old one whole)."""
        self.run.update(status=status, ended_utc=now_utc(), **details)
        write_json_atomic(self.path / MARKER, self.run)
        old = self.out_dir.parent / f".{self.out_dir.name}.old-{os.getpid()}"
        if self.out_dir.exists():
            os.replace(self.out_dir, old)
        os.replace(self.path, self.out_dir)
        shutil.rmtree(old, ignore_errors=True)
        return self.out_dir
