"""`twin calibrate`: refit the model's unknowns on mujoco.sysid and compare every calibration
target (with their intervals: --results); or, with --from-logs DIR, fit the drive's unknowns to a
user's own robot logs (calibration/logs.py)."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from calibration.fit_report import DETERMINED_FRACTION, fit_record, fit_section, identifiability, update_results
from calibration.identify import SysidMissing, require_sysid
from calibration.logs import LogError, fit_logs, read_logs
from calibration.targets import check_all, format_results
from experiments.engine import LocalEngine
from model.fitted import FITTED, FITTED_FILE, FITTED_FILE_VARIABLE, PACKAGE_FITTED_FILE, default_write_path, source_checkout, \
    write_fitted
from model.params import DEFAULT_PARAMS

USER_ERRORS = (SysidMissing, LogError)

# --write or --results without a file: the source checkout's files. A text no file name can be
# (a NUL), compared by value: an object compared by identity stops matching if the module is
# loaded twice, and became a file named "<object object at 0x...>" once
_SOURCE_TREE = "\0source tree"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--check-only", action="store_true", help="measure the targets with the present parameters")
    parser.add_argument("--write", nargs="?", const=_SOURCE_TREE, default=None, metavar="FILE",
                        help="write the fitted values: into FILE (read back with TWIN_FITTED_FILE=FILE), or without "
                             "FILE into model/fitted.json, only in a source checkout")
    parser.add_argument("--results", nargs="?", const=_SOURCE_TREE, default=None, metavar="FILE",
                        help="write the fit's intervals, correlation and identifiability into FILE's generated "
                             "section and FILE.json (without FILE: calibration/RESULTS.md, only in a source checkout)")
    parser.add_argument("--from-logs", metavar="DIR",
                        help="fit the drive's unknowns to your robot's logs (DIR/*.csv, the format in "
                             "calibration/logs.py) instead of the thesis's targets; --write FILE writes them")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="the final measurements at a time (default: the cores); the fit runs in turn")
    parser.add_argument("--quiet", action="store_true")


def run(args: argparse.Namespace) -> int:
    if args.from_logs is not None:
        return run_from_logs(args)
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
    intervals = {r.key: list(r.interval[:2]) if r.determined else None for r in identifiability(fits)} if fits else {}
    if results_file is not None:
        # the committed column: what the parameter set reads after this command (the fit, where --write replaces it)
        committed = fitted if target is not None and target.resolve() == FITTED_FILE.resolve() else FITTED
        update_results(results_file, fit_section(fits, committed, elapsed, "twin calibrate --results"))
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
    path = default_write_path() if written == _SOURCE_TREE else Path(str(written))
    if path.is_dir() or not os.access(path.parent if str(path.parent) else ".", os.W_OK):
        raise ValueError(f"--write: cannot write {path} (a folder, or a folder that is not writable)")
    return path


def results_target(written: object) -> Path:
    """Where ``--results`` goes: a named markdown file, or calibration/RESULTS.md of a source checkout."""
    if written == _SOURCE_TREE:
        root = source_checkout()
        if root is None:
            raise ValueError("--results without a file writes calibration/RESULTS.md of a source checkout; name a file")
        return root / "calibration" / "RESULTS.md"
    path = Path(str(written))
    if not path.is_file():
        raise ValueError(f"--results: {path} is not a file (the generated section is written into an existing one)")
    return path


def run_from_logs(args: argparse.Namespace) -> int:
    """`--from-logs DIR`: the drive's unknowns fitted to a user's logs, printed with their 95%
    intervals (calculate_intervals) and written, with the committed floor values, to --write FILE."""
    if args.check_only or args.results is not None:
        raise ValueError("--from-logs fits your logs: it goes with --write FILE, not --check-only or --results")
    if args.write == _SOURCE_TREE:
        raise ValueError("--from-logs --write needs a FILE (your robot's parameters, not the package's)")
    target = None if args.write is None else write_target(args.write)
    require_sysid()
    logs = read_logs(Path(args.from_logs))
    if not args.quiet:
        print(f"fitting the drive's unknowns to {len(logs)} log(s) in {args.from_logs} on the twin ...", file=sys.stderr)
    fit = fit_logs(logs, DEFAULT_PARAMS)
    rows = {}
    for k, u in enumerate(fit.unknowns):
        value, half = fit.values[u.key], float(fit.half_widths[k])
        determined = bool(np.isfinite(half) and half < DETERMINED_FRACTION * abs(value))
        rows[u.key] = {"value": value, "half_width_95": half if np.isfinite(half) else None, "determined": determined}
    if target is not None:
        write_fitted(dict(FITTED) | fit.values, target)
        print(f"parameters written to {target} (twin run --params {target}; the floors' values are the committed "
              "ones: these protocols do not turn the wheels)", file=sys.stderr)
    if args.json:
        print(json.dumps({"fitted": rows, "twin_runs": fit.evaluations}, indent=2))
    else:
        for key, r in rows.items():
            band = f"+/- {r['half_width_95']:.3g} (95%)" if r["determined"] else "not determined by these logs"
            print(f"{key} = {r['value']:.6g}  {band}")
    return 0
