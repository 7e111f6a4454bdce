"""`twin calibrate`: refit the model's unknowns and compare every calibration target."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from calibration.targets import check_all, format_results
from experiments.engine import LocalEngine
from model.fitted import FITTED_FILE_VARIABLE, PACKAGE_FITTED_FILE, default_write_path, write_fitted

_SOURCE_TREE = object()  # --write without a file: the source checkout's model/fitted.json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--check-only", action="store_true", help="measure the targets with the present parameters")
    parser.add_argument("--write", nargs="?", const=_SOURCE_TREE, default=None, metavar="FILE",
                        help="write the fitted values: into FILE (read back with TWIN_FITTED_FILE=FILE), or without "
                             "FILE into model/fitted.json, only in a source checkout")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="independent trials at a time (default: the cores)")
    parser.add_argument("--quiet", action="store_true")


def run(args: argparse.Namespace) -> int:
    if args.write is not None and args.check_only:
        raise ValueError("--write writes what a fit found: it cannot go with --check-only")
    target = None if args.write is None else write_target(args.write)
    engine = LocalEngine(args.jobs)
    if not args.quiet:
        print(f"{'checking' if args.check_only else 'fitting and checking'} the calibration targets on the twin, "
              f"{engine.jobs} trials at a time ...", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if not args.quiet and (done == total or done % max(1, total // 10) == 0):
            print(f"  friction grid: {done}/{total} trials", file=sys.stderr)

    results, fitted = check_all(fit=not args.check_only, engine=engine, progress=progress)
    if target is not None:
        write_fitted(fitted, target)
        reads = "the parameter set reads them" if target == PACKAGE_FITTED_FILE else \
            f"the parameter set reads them with {FITTED_FILE_VARIABLE}={target}"
        print(f"fitted values written to {target} ({reads})", file=sys.stderr)
    if args.json:
        print(json.dumps({"targets": [dict(vars(r), relative_error=r.relative_error, met=r.met) for r in results],
                          "fitted": fitted}, indent=2))
    else:
        print(format_results(results, fitted))
    return 0


def write_target(written: object) -> Path:
    """Where ``--write`` goes, checked before the fit runs: a named file in a writable folder,
    or the source checkout's model/fitted.json (an installed package refuses: name a file)."""
    path = default_write_path() if written is _SOURCE_TREE else Path(str(written))
    if path.is_dir() or not os.access(path.parent if str(path.parent) else ".", os.W_OK):
        raise ValueError(f"--write: cannot write {path} (a folder, or a folder that is not writable)")
    return path
