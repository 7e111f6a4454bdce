"""The `twin` command line.

    twin model info [--json] [--arena NAME] [--floor NAME]
    twin model export --out DIR
    twin render --out frame.png [--arena NAME] [--floor NAME] [--view robot|arena]
    twin design [--json] [--root-locus FILE.png]
    twin calibrate [--json] [--check-only | --write [FILE]] [--results [FILE]] [--from-logs DIR]
    twin bands [--samples N] [--experiments A,B] [--jobs N] [--out FILE] [--runs DIR] [--quick]
    twin list
    twin run EXPERIMENT [--out DIR] [--seed N] [--no-rerun] [--quick] [--force] [--set PATH=VALUE]...
    twin sweep EXPERIMENT [--seeds 0:8] [--set PATH=V1,V2]... [--sample PATH=LOW:HIGH --samples N]
               [--jobs N] [--backend local|ray] [--address HOST:PORT] [--out DIR]
    twin view FILE.rrd [--web] [--port N]
    twin bench [--json]
    twin reproduce [--out DIR] [--update-committed] [--chapter N] [--jobs N]

A user mistake (an unknown arena, an impossible parameter) is a one-line error and exit
code 2, never a traceback. Each command is a module of cli/commands/, imported by name only when
it runs (cli/README.md), so `twin --help` and `twin --version` start at once.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import signal
import sys
import threading
from types import ModuleType
from typing import Sequence

import twin  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from cli.commands import COMMANDS
from cli.common import EXIT_FAILED, EXIT_USAGE, DeferredInterrupt, Parser
from experiments.output import Interrupted, raise_interrupted


def package_version() -> str:
    """The installed package's version (from its metadata; pyproject.toml is the one source)."""
    try:
        return importlib.metadata.version("durham-synchro-twin")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree that was not installed
        return "unknown (not installed)"


def command_named(argv: Sequence[str]) -> str | None:
    """The command ``argv`` asks for: its first word that is not an option (the top level's
    only options, --help and --version, take no value)."""
    return next((word for word in argv if not word.startswith("-")), None)


def load_command(name: str) -> ModuleType:
    """The command's module, cli/commands/NAME.py, imported now (the one import by name in the
    project, cli/README.md): only the command that runs pays for its stack."""
    return importlib.import_module(f"cli.commands.{name}")


def build_parser(argv: Sequence[str] = ()) -> tuple[argparse.ArgumentParser, ModuleType | None]:
    """The parser, with the options of the command ``argv`` names (its module loaded; the other
    commands appear by name and help only), and that module (None when argv names none)."""
    parser = Parser(prog="twin", description="Digital twin of Robinson's 1996 Durham synchro-drive robot.")
    parser.add_argument("--version", action="version", version=f"twin {package_version()}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    chosen, module = command_named(argv), None
    for name, summary in COMMANDS.items():
        command = commands.add_parser(name, help=summary, description=summary)
        if name == chosen:
            module = load_command(name)
            module.add_arguments(command)
    return parser, module


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    module = None
    previous = signal.signal(signal.SIGTERM, raise_interrupted) if threading.current_thread() is threading.main_thread() \
        else None
    try:  # the command's import too: Ctrl-C while numba or mujoco loads is a stop, not a traceback
        with DeferredInterrupt():
            parser, module = build_parser(argv)
        if not argv:  # `twin` alone: what it can do, not an error about a missing command
            parser.print_help()
            return 0
        args = parser.parse_args(argv)
        return module.run(args)
    except (KeyboardInterrupt, Interrupted) as stop:
        number = stop.signal_number if isinstance(stop, Interrupted) else signal.SIGINT
        where = ""
        if isinstance(stop, Interrupted) and stop.folder is not None:
            where = f" at t = {stop.sim_time_s} s simulated; {stop.folder} is marked interrupted (run.json)"
        print(f"twin: stopped by {signal.Signals(number).name}{where}", file=sys.stderr)
        return 128 + number
    except BrokenPipeError:  # output piped into `head` and the like
        return 0
    except (ValueError, *getattr(module, "USER_ERRORS", ())) as error:
        print(f"twin: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except (OSError, *getattr(module, "FAILURES", ())) as error:
        print(f"twin: error: {error}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
