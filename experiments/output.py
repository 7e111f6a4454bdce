"""An experiment's output folder as a transaction (issue 18), and what a run may replace (issue 30).

A run writes into a staging folder beside its output folder and moves it into place when it
ends, so a folder never mixes two runs. Every folder holds ``run.json``: what ran, the seed, when,
how it ended (``complete``, ``failed``, ``interrupted``, with the simulated time it had reached)
and the files the run wrote, so an unfinished folder never looks finished.

What a run may replace: an absent or empty folder, or one holding a run of the same experiment;
with ``force`` one holding another experiment's run. Never a folder that holds files no run
wrote (not in its ``run.json``), a damaged ``run.json``, the working directory (or a folder
holding it), a read-only folder, or the source tree's committed ``results/``. A run that fails
or is interrupted leaves a complete run it would have replaced in place: its own outputs go to
``DIR.failed`` or ``DIR.interrupted`` beside it. One run at a time writes into a folder (a lock
beside it); staging folders that a killed run left are removed by the next run into that folder.
"""

from __future__ import annotations

import datetime
import fcntl
import json
import os
import shutil
import stat
import sys
from pathlib import Path
from typing import Any

MARKER = "run.json"
SOURCE_TREE = Path(__file__).resolve().parent.parent  # the folder holding the project's packages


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


def committed_results() -> Path | None:
    """The source tree's committed ``results/`` (the README's tables are rendered from its
    summary.json), or None when the project runs from an installed package."""
    folder = SOURCE_TREE / "results"
    return folder if (SOURCE_TREE / "pyproject.toml").is_file() and folder.is_dir() else None


def check_not_committed(out_dir: Path, update_committed: bool | None = None) -> None:
    """Refuse the committed ``results/``, or a folder holding it. With ``update_committed`` True
    the folder itself is allowed (`twin reproduce --update-committed`); None: the caller has no
    such choice (a run, a sweep)."""
    committed = committed_results()
    if committed is None:
        return
    target = out_dir.resolve()
    if target == committed and update_committed:
        return
    if target == committed or committed.is_relative_to(target):
        offer = target == committed and update_committed is not None
        raise OutputFolderError(f"{out_dir} {'is' if target == committed else 'holds'} the source tree's committed "
                                "results/ (the README's tables are rendered from its summary.json); name another "
                                "folder" + (", or add --update-committed to rewrite them" if offer else ""))


def check_writable(folder: Path) -> None:
    """Refuse a folder that is a file, or one that exists read-only (even for root, who could
    write into it: its owner made it read-only)."""
    if folder.exists() and not folder.is_dir():
        raise OutputFolderError(f"{folder} is a file, not a folder")
    if folder.is_dir() and (not os.access(folder, os.W_OK) or not folder.stat().st_mode & stat.S_IWUSR):
        raise OutputFolderError(f"{folder} is read-only; make it writable or choose another folder")


def _run_files(folder: Path) -> set[str]:
    """Every file under ``folder`` but run.json, as paths relative to it."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if not p.is_dir()} - {MARKER}


def read_marker(folder: Path) -> dict[str, Any]:
    """The folder's run.json; OutputFolderError when it cannot be read as a run's."""
    try:
        marker = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError) as error:
        raise OutputFolderError(f"{folder / MARKER} cannot be read ({type(error).__name__}); choose another folder, "
                                "or remove it if it holds nothing of yours") from None
    if not isinstance(marker, dict) or not isinstance(marker.get("experiment"), str):
        raise OutputFolderError(f"{folder / MARKER} does not name the experiment that wrote it; choose another folder, "
                                "or remove it if it holds nothing of yours")
    return marker


def check_output_folder(out_dir: Path, experiment: str, force: bool) -> None:
    """Refuse a folder that a run of ``experiment`` may not replace (the module's docstring)."""
    if str(out_dir) == "":
        raise OutputFolderError("the output folder must be named (got an empty name)")
    check_writable(out_dir)
    if Path.cwd().resolve().is_relative_to(out_dir.resolve()):
        raise OutputFolderError(f"{out_dir} holds the working directory, which a run never replaces; name a folder "
                                "inside it (as results/NAME)")
    check_not_committed(out_dir)
    if not out_dir.exists() or not any(out_dir.iterdir()):
        return
    if not (out_dir / MARKER).is_file():
        raise OutputFolderError(f"{out_dir} holds files that no run wrote (no {MARKER}); choose another folder")
    marker = read_marker(out_dir)
    if isinstance(marker.get("files"), list):
        foreign = sorted(_run_files(out_dir) - set(marker["files"]))
        if foreign:
            shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
            raise OutputFolderError(f"{out_dir} holds files that no run wrote ({shown}); move them or choose another "
                                    "folder")
    if marker["experiment"] != experiment and not force:
        raise OutputFolderError(f"{out_dir} holds the results of {marker['experiment']!r}, not {experiment!r}; "
                                "choose another folder or --force to replace it")


class FolderLock:
    """One writer at a time into ``folder``: an exclusive lock on ``.NAME.lock`` beside it,
    released when the writer ends (or dies: the system drops a dead process's locks)."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.path = folder.parent / f".{folder.name}.lock"
        self._fd: int | None = None

    def acquire(self) -> "FolderLock":
        try:
            self.folder.parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise OutputFolderError(f"cannot write into {self.folder.parent}: {error.strerror}") from None
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as error:
                raise OutputFolderError(f"cannot write into {self.folder.parent}: {error.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "another process"
                os.close(fd)
                raise OutputFolderError(f"another run (process {holder}) is writing into {self.folder}; wait for it "
                                        "to end or choose another folder") from None
            try:  # the file may have been removed by its last holder between open and lock: retry
                if os.fstat(fd).st_ino == os.stat(self.path).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            self.path.unlink(missing_ok=True)  # while still held: a newcomer then locks a new file
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def remove_leftovers(out_dir: Path) -> None:
    """With ``out_dir``'s lock held (no run is writing it): remove the staging folders and old
    copies beside it that killed runs left (each holds a run.json, or nothing), saying so."""
    for leftover in sorted(out_dir.parent.glob(f".{out_dir.name}.staging-*")) + \
            sorted(out_dir.parent.glob(f".{out_dir.name}.old-*")):
        if not leftover.is_dir():
            continue
        if (leftover / MARKER).is_file() or not any(leftover.iterdir()):
            shutil.rmtree(leftover, ignore_errors=True)
            print(f"twin: removed {leftover}, left by a run that was killed", file=sys.stderr)
        else:
            print(f"twin: warning: {leftover} looks like a killed run's staging folder but holds no {MARKER}; "
                  "left as it is", file=sys.stderr)


def _holds_complete_run(folder: Path) -> bool:
    try:
        return json.loads((folder / MARKER).read_text()).get("status") == "complete"
    except (OSError, ValueError, AttributeError):
        return False


class Staging:
    """The staging folder of one run of ``experiment`` into ``out_dir``, with the folder's lock
    held from here until :meth:`finish`."""

    def __init__(self, out_dir: Path, experiment: str, seed: int, quick: bool, force: bool = False):
        self.out_dir = out_dir
        self.path = out_dir.parent / f".{out_dir.name}.staging-{os.getpid()}"
        self.lock = FolderLock(out_dir).acquire()
        try:
            check_output_folder(out_dir, experiment, force)  # again, now that no other run can write it
            remove_leftovers(out_dir)
            self.path.mkdir()
        except OSError as error:
            self.lock.release()
            raise OutputFolderError(f"cannot write into {out_dir.parent}: {error.strerror}") from None
        except BaseException:
            self.lock.release()
            raise
        self.run = {"experiment": experiment, "seed": seed, "quick": quick, "status": "running",
                    "started_utc": now_utc()}
        write_json_atomic(self.path / MARKER, self.run)

    def finish(self, status: str, **details: Any) -> Path:
        """Mark how the run ended and move the folder into place, replacing the old one whole;
        a run that did not complete goes beside a complete one instead (``DIR.failed``,
        ``DIR.interrupted``). Returns where the run's folder now is."""
        try:
            self.run.update(status=status, ended_utc=now_utc(), files=sorted(_run_files(self.path)), **details)
            write_json_atomic(self.path / MARKER, self.run)
            target = self.out_dir
            if status != "complete" and _holds_complete_run(self.out_dir):
                target = self.out_dir.with_name(f"{self.out_dir.name}.{status}")
                if target.exists() and not (target / MARKER).is_file():
                    target = target.with_name(f"{target.name}-{os.getpid()}")
            old = target.parent / f".{target.name}.old-{os.getpid()}"
            if target.exists():
                os.replace(target, old)
            os.replace(self.path, target)
            shutil.rmtree(old, ignore_errors=True)
            return target
        finally:
            self.lock.release()
