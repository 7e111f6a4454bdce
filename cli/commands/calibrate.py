"""`twin calibrate`: refit the model's unknowns and compare every calibration target."""

from __future__ import annotations

import argparse
import json
import sys

from calibration.targets import check_all, format_results
from experiments.engine import LocalEngine
from model.fitted import FITTED_FILE, write_fitted


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--check-only", action="store_true", help="measure the targets with the present parameters")
    parser.add_argument("--write", action="store_true",
                        help="write the fitted values into model/fitted.json, the parameter set's fitted values")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="independent trials at a time (default: the cores)")
    parser.add_argument("--quiet", action="store_true")


def run(args: argparse.Namespace) -> int:
    if args.write and args.check_only:
        raise ValueError("--write writes what a fit found: it cannot go with --check-only")
    engine = LocalEngine(args.jobs)
    if not args.quiet:
        print(f"{'checking' if args.check_only else 'fitting and checking'} the calibration targets on the twin, "
              f"{engine.jobs} trials at a time ...", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if not args.quiet and (done == total or done % max(1, total // 10) == 0):
            print(f"  friction grid: {done}/{total} trials", file=sys.stderr)

    results, fitted = check_all(fit=not args.check_only, engine=engine, progress=progress)
    if args.write:
        write_fitted(fitted)
        print(f"fitted values written to {FITTED_FILE} (the parameter set reads them)", file=sys.stderr)
    if args.json:
        print(json.dumps({"targets": [dict(vars(r), relative_error=r.relative_error, met=r.met) for r in results],
                          "fitted": fitted}, indent=2))
    else:
        print(format_results(results, fitted))
    return 0
