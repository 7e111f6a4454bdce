"""What the commands share: the exit codes, the parser that words its errors plainly, the
checks of options several commands take."""

from __future__ import annotations

import argparse
import sys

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
