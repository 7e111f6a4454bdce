"""What the commands share: the exit codes, the parser that words its errors plainly, the
checks of options several commands take, Ctrl-C held while a command's stack loads."""

from __future__ import annotations

import argparse
import signal
import sys
import threading

EXIT_USAGE = 2  # a user's mistake: one line on stderr, nothing written
EXIT_FAILED = 1  # the command ran and failed (a run's physics, rendering, the file system)


class Parser(argparse.ArgumentParser):
    """argparse, but an unknown choice lists what is known in plain words."""

    def error(self, message: str) -> None:  # argparse exits with code 2 as well
        if message.endswith("expected one argument"):  # argparse takes a value such as -1:3 for an option
            message += " (a value that starts with '-' goes after '=', as --seeds=-1:3)"
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def check_out(text: str | None) -> str | None:
    """``--out``: absent, or a name (an empty one is a mistake, not the working folder)."""
    if text == "":
        raise ValueError("--out must name a folder (got an empty name)")
    return text


class DeferredInterrupt:
    """Ctrl-C held while the command line's modules load, raised as KeyboardInterrupt once they
    have: a KeyboardInterrupt inside a compiled extension's module initialisation (mujoco's,
    numba's) comes out as an ImportError with a traceback, or kills the process by the signal,
    depending on the instant; held, it is always the one-line stop (exit 130). Only the main
    thread has signal handlers; elsewhere this does nothing."""

    def __init__(self) -> None:
        self.pending = False
        self._previous = None

    def __enter__(self) -> "DeferredInterrupt":
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._hold)
        return self

    def _hold(self, signum, frame) -> None:
        self.pending = True

    def __exit__(self, kind, error, trace) -> bool:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self.pending and kind is None:
            raise KeyboardInterrupt
        return False
