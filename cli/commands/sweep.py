"""`twin sweep`: one experiment over seeds and parameter values, in parallel, resumable."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli.common import EXIT_FAILED, check_out
from experiments.engine import BACKENDS, EngineError, check_jobs, make_engine
from experiments.sweep import check_plan, check_sweep_folder, parse_grid, parse_ranges, parse_seeds, run_sweep
from model.arenas import UnknownNameError

USER_ERRORS = (EngineError, UnknownNameError)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", metavar="EXPERIMENT", help="its name (see `twin list`)")
    parser.add_argument("--seeds", default="0:8", help="START:STOP, a seed, or seeds with commas (default 0:8)")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=V1,V2,...", dest="grid",
                        help="values to sweep a path over (the grid of every --set); repeatable")
    parser.add_argument("--fix", action="append", default=[], metavar="PATH=VALUE",
                        help="an override every run of the sweep takes; repeatable")
    parser.add_argument("--sample", action="append", default=[], metavar="PATH=LOW:HIGH",
                        help="a range to sample (a Latin hypercube of --samples points); repeatable")
    parser.add_argument("--samples", type=int, default=None, metavar="N")
    parser.add_argument("--sample-seed", type=int, default=0, metavar="N", help="the hypercube's seed (default 0)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N", help="runs at a time (default: the cores)")
    parser.add_argument("--backend", default="local", choices=BACKENDS, help="local process pool (default) or ray")
    parser.add_argument("--address", default=None, metavar="HOST:PORT", help="a Ray cluster to join (--backend ray)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default: results/sweeps/EXPERIMENT)")
    parser.add_argument("--quick", action="store_true", help="the experiment's quick variant")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def run(args: argparse.Namespace) -> int:
    """Everything is checked (the experiment, every path and value, the engine) before the
    output folder is touched."""
    out = check_sweep_folder(Path(check_out(args.out) or Path("results") / "sweeps" / args.experiment))
    if args.jobs is not None:
        check_jobs(args.jobs)
    plan = check_plan(args.experiment, parse_seeds(args.seeds), parse_grid(args.grid), parse_ranges(args.sample),
                      args.samples, args.sample_seed, args.quick, args.fix)
    engine = make_engine(args.backend, args.jobs, args.address)  # an EngineError is the user's (USER_ERRORS)
    try:
        if not args.quiet:
            print(f"sweep of {args.experiment}: {len(plan.specs)} runs on the {engine.name} engine, "
                  f"{engine.jobs} at a time, into {out}", file=sys.stderr)
        result = run_sweep(plan, out, engine, progress=not args.quiet)
    finally:
        engine.close()
    print(out / "summary.md")
    if result.failed:
        print(f"twin sweep: {result.failed} of {len(result.rows)} runs failed (their errors are in runs.csv)",
              file=sys.stderr)
        return EXIT_FAILED
    return 0
