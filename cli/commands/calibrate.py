"""`twin calibrate`: refit the model's unknowns and compare every calibration target."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from calibration.fit_report import fit_record, fit_section, identifiability, update_results
from calibration.identify import SysidMissing, require_sysid
from calibration.targets import check_all, format_results
from experiments.engine import LocalEngine
from model.fitted import FITTED, FITTED_FILE_VARIABLE, PACKAGE_FITTED_FILE, default_write_path, source_checkout, \
    write_fitted

USER_ERRORS = (SysidMissing,)

_SOURCE_TREE = object()  # --write without a file: the source checkout's model/fitted.json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--check-only", action="store_true", help="measure the targets with the present parameters")
    parser.add_argument("--write", nargs="?", const=_SOURCE_TREE, default=None, metavar="FILE",
                        help="write the fitted values: into FILE (read back with TWIN_FITTED_FILE=FILE), or without "
                             "FILE into model/fitted.json, only in a source checkout")
    parser.add_argument("--results", nargs="?", const=_SOURCE_TREE, default=None, metavar="FILE",
                        help="write the fit's intervals, correlation and identifiability into FILE's generated "
                             "section and FILE.json (without FILE: calibration/RESULTS.md, only in a source checkout)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="the final measurements at a time (default: the cores); the fit runs in turn")
    parser.add_argument("--quiet", action="store_true")


def run(args: argparse.Namespace) -> int:
    if args.write is not None and args.check_only:
        raise ValueError("--write writes what a fit found: it cannot go with --check-only")
    if args.results is not None and args.check_only:
        raise ValueError("--results writes what a fit found: it cannot go with --check-only")
    target = None if args.write is None else write_target(args.write)
    results_file = None if args.results is None else results_target(args.results)
    if not args.check_only:
        require_sysid()
    engine = LocalEngine(args.jobs)
    if not args.quiet:
        print(f"{'checking' if args.check_only else 'fitting and checking'} the calibration targets on the twin ...",
              file=sys.stderr)

    def progress(message: str) -> None:
        if not args.quiet:
            print(f"  fitting {message} ...", file=sys.stderr)

    started = time.perf_counter()
    results, fitted, fits = check_all(fit=not args.check_only, engine=engine, progress=progress)
    elapsed = time.perf_counter() - started
    if not args.quiet:
        print(f"  {elapsed:.0f} s", file=sys.stderr)
    intervals = {r.key: [r.value - r.half_width, r.value + r.half_width] if r.determined else None
                 for r in identifiability(fits)} if fits else {}
    if results_file is not None:
        update_results(results_file, fit_section(fits, FITTED, elapsed, "twin calibrate --results"))
        record = results_file.with_suffix(".json")
        record.write_text(json.dumps(fit_record(fits), indent=2) + "\n")
        print(f"the fit's intervals written to {results_file} and {record}", file=sys.stderr)
    if target is not None:
        write_fitted(fitted, target)
        reads = "the parameter set reads them" if target == PACKAGE_FITTED_FILE else \
            f"the parameter set reads them with {FITTED_FILE_VARIABLE}={target}"
        print(f"fitted values written to {target} ({reads})", file=sys.stderr)
    if args.json:
        print(json.dumps({"targets": [dict(vars(r), relative_error=r.relative_error, met=r.met) for r in results],
                          "fitted": fitted, "intervals_95": intervals}, indent=2))
    else:
        print(format_results(results, fitted, intervals))
    return 0


def write_target(written: object) -> Path:
    """Where ``--write`` goes, checked before the fit runs: a named file in a writable folder,
    or the source checkout's model/fitted.json (an installed package refuses: name a file)."""
    path = default_write_path() if written is _SOURCE_TREE else Path(str(written))
    if path.is_dir() or not os.access(path.parent if str(path.parent) else ".", os.W_OK):
        raise ValueError(f"--write: cannot write {path} (a folder, or a folder that is not writable)")
    return path


def results_target(written: object) -> Path:
    """Where ``--results`` goes: a named markdown file, or calibration/RESULTS.md of a source checkout."""
    if written is _SOURCE_TREE:
        root = source_checkout()
        if root is None:
            raise ValueError("--results without a file writes calibration/RESULTS.md of a source checkout; name a file")
        return root / "calibration" / "RESULTS.md"
    path = Path(str(written))
    if not path.is_file():
        raise ValueError(f"--results: {path} is not a file (the generated section is written into an existing one)")
    return path
