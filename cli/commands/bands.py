"""`twin bands`: the Chapter 7 predictions that depend on the fitted unknowns, run over the fit's
confidence region (calibration/bands.py), into results/bands.json beside seed 0's values."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from calibration.bands import (BAND_EXPERIMENTS, CURVATURE_SAMPLES, DEFAULT_SAMPLES, BandsError, check_experiments,
                               check_samples, load_region, run_bands, write_bands)
from cli.common import check_out
from experiments.engine import BACKENDS, EngineError, check_jobs, make_engine
from experiments.sweep import check_sweep_folder
from model.arenas import UnknownNameError
from model.fitted import source_checkout

USER_ERRORS = (BandsError, EngineError, UnknownNameError)
FIT_RECORD = Path("calibration") / "RESULTS.json"  # `twin calibrate --results` writes it


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, metavar="N",
                        help=f"parameter sets, the committed one included (default {DEFAULT_SAMPLES})")
    parser.add_argument("--curvature-samples", type=int, default=CURVATURE_SAMPLES, metavar="M",
                        help=f"the curvature's runs (30 s of CPU each) for the first M sets only (default "
                             f"{CURVATURE_SAMPLES})")
    parser.add_argument("--sample-seed", type=int, default=0, metavar="N", help="the draws' seed (default 0)")
    parser.add_argument("--experiments", default=",".join(BAND_EXPERIMENTS), metavar="A,B",
                        help=f"which of them, with commas (default all: {','.join(BAND_EXPERIMENTS)})")
    parser.add_argument("--fit", type=Path, default=None, metavar="FILE",
                        help="the fit's record (default: the source checkout's calibration/RESULTS.json)")
    parser.add_argument("--out", default=None, metavar="FILE",
                        help="the bands file (default: the source checkout's results/bands.json)")
    parser.add_argument("--runs", default="out/bands", metavar="DIR",
                        help="the runs' folder (default out/bands; a rerun reuses its complete runs)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N", help="runs at a time (default: the cores)")
    parser.add_argument("--backend", default="local", choices=BACKENDS, help="local process pool (default) or ray")
    parser.add_argument("--address", default=None, metavar="HOST:PORT", help="a Ray cluster to join (--backend ray)")
    parser.add_argument("--quick", action="store_true", help="the experiments' quick variants (a test, not the bands)")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def _in_checkout(relative: Path, option: str) -> Path:
    root = source_checkout()
    if root is None:
        raise ValueError(f"{option} without a file means {relative} of a source checkout; name a file")
    return root / relative


def run(args: argparse.Namespace) -> int:
    """Everything is checked (the fit's record, the experiments, the samples, the engine) before a run starts."""
    if args.jobs is not None:
        check_jobs(args.jobs)
    out = Path(check_out(args.out)) if args.out is not None else _in_checkout(Path("results") / "bands.json", "--out")
    if out.is_dir() or not out.parent.is_dir():
        raise ValueError(f"--out: {out} must be a file in an existing folder")
    fit = args.fit if args.fit is not None else _in_checkout(FIT_RECORD, "--fit")
    region = load_region(fit)
    experiments = check_experiments([name.strip() for name in args.experiments.split(",") if name.strip()])
    check_samples(args.samples)
    if args.sample_seed < 0:
        raise ValueError(f"--sample-seed is a whole number, at least 0, got {args.sample_seed}")
    check_samples(args.curvature_samples, "--curvature-samples")
    runs = check_sweep_folder(Path(check_out(args.runs)))
    engine = make_engine(args.backend, args.jobs, args.address)  # an EngineError is the user's (USER_ERRORS)
    try:
        if not args.quiet:
            print(f"bands: {args.samples} parameter sets from {fit} x {len(experiments)} experiment(s) on the "
                  f"{engine.name} engine, {engine.jobs} at a time, runs in {args.runs}", file=sys.stderr)
        document = run_bands(region, runs, engine, args.samples, experiments, args.sample_seed,
                             args.quick, not args.quiet, args.curvature_samples)
    finally:
        engine.close()
    write_bands(out, document)
    met = document.get("case_1_target_met")
    if not args.quiet:
        print(f"bands: {document['run']['runs']} runs ({document['run']['ran']} run now, "
              f"{document['run']['failed']} failed) in {document['run']['wall_s']:.0f} s"
              + (f"; {met['samples']} of {met['of']} sets meet the case-1 target" if met else ""), file=sys.stderr)
    print(out)
    return 0
