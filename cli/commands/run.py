"""`twin run`: one experiment into a folder (metrics.json, plots, recording.rrd)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cli.common import EXIT_FAILED, check_out
from experiments.output import MARKER
from experiments.registry import get_experiment
from experiments.runner import ExperimentFailed, check_seed, run_experiment
from model.arenas import UnknownNameError
from model.fitted import drive_values

USER_ERRORS = (UnknownNameError,)
EXIT_RECORDING_LOST = 3  # the run completed and its metrics are written, but a recording was lost


def _seed(text: str) -> int:
    """--seed: a whole number, at least 0 (argparse's one-line error otherwise, naming --seed)."""
    try:
        return check_seed(int(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"the seed must be a whole number, at least 0, got {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("experiment", metavar="EXPERIMENT", help="its name (see `twin list`)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default: results/EXPERIMENT)")
    parser.add_argument("--seed", type=_seed, default=0,
                        help="random seed (default 0); the same seed gives the same numbers")
    parser.add_argument("--force", action="store_true",
                        help="replace an output folder that holds another experiment's run (never files no run "
                             "wrote, nor a folder holding the working directory)")
    parser.add_argument("--no-rerun", action="store_true",
                        help="do not write the Rerun recording (nor its trajectories.csv)")
    parser.add_argument("--quick", action="store_true", help="a shortened variant (for tests)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="overrides",
                        help="override a parameter (drive.gearbox_friction_nm=0.08), the twin's configuration "
                             "(floor=carpet, eeruf.period_s=0.15) or an option (options.seconds=60); repeatable")
    parser.add_argument("--params", metavar="FILE", help="the drive's fitted values from FILE (`twin calibrate "
                        "--write FILE` or `--from-logs DIR --write FILE`); a --set of the same path wins")


def run(args: argparse.Namespace) -> int:
    get_experiment(args.experiment)  # a clear error before any work
    out = Path(check_out(args.out) or Path("results") / args.experiment)
    overrides = list(args.overrides)
    if args.params:
        given = {a.partition("=")[0].strip() for a in overrides}
        overrides += [f"{k}={v!r}" for k, v in drive_values(Path(args.params)).items() if k not in given]
    try:
        run_experiment(args.experiment, out, seed=args.seed, quick=args.quick, rerun=not args.no_rerun,
                       progress=not args.quiet, force=args.force, overrides=overrides)
    except ExperimentFailed as error:
        print(f"twin: run failed: {error}", file=sys.stderr)
        return EXIT_FAILED
    print(out / "metrics.json")
    recording = json.loads((out / MARKER).read_text()).get("recording")
    return 0 if recording == "complete" else EXIT_RECORDING_LOST
