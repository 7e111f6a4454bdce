"""`twin reproduce`: the main job, the thesis reproduced into one report folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli.common import EXIT_USAGE, check_out
from reports.distributions import FULL_SEEDS, HYPERCUBE_SAMPLES
from reports.reproduce import AVAILABLE_CHAPTERS, reproduce


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="results", metavar="DIR",
                        help="output folder (default: results; the source tree's committed results/ only with "
                             "--update-committed)")
    parser.add_argument("--update-committed", action="store_true",
                        help="allow writing into the source tree's committed results/ (the README's tables are "
                             "rendered from its summary.json)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--chapter", type=int, action="append", metavar="N",
                        help="a chapter to reproduce (repeatable; default: all that the twin has: 4, 5, 7, 8)")
    parser.add_argument("--quick", action="store_true", help="shortened experiments (for tests)")
    parser.add_argument("--full", action="store_true",
                        help=f"Chapter 8 also as distributions: {FULL_SEEDS} seeds and a {HYPERCUBE_SAMPLES}-point "
                             "hypercube of the drift's unknowns per experiment (resumable)")
    parser.add_argument("--seeds", type=int, default=None, metavar="N",
                        help=f"with --full: seeds per experiment (default {FULL_SEEDS}, at least 2)")
    parser.add_argument("--points", type=int, default=None, metavar="N",
                        help=f"with --full: hypercube points per experiment (default {HYPERCUBE_SAMPLES}, at least 4)")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="runs at a time in separate processes (default: the machine's cores); "
                             "the report is the same for any N")


def run(args: argparse.Namespace) -> int:
    chapters = tuple(args.chapter) if args.chapter else AVAILABLE_CHAPTERS
    out = Path(check_out(args.out))
    if args.jobs is not None and args.jobs < 1:
        print(f"twin reproduce: error: --jobs must be at least 1, got {args.jobs}", file=sys.stderr)
        return EXIT_USAGE
    for flag, value, least in (("--seeds", args.seeds, 2), ("--points", args.points, 4)):
        if value is not None and not args.full:
            print(f"twin reproduce: error: {flag} sizes --full's distributions: give --full too", file=sys.stderr)
            return EXIT_USAGE
        if value is not None and value < least:
            print(f"twin reproduce: error: {flag} must be at least {least}, got {value}", file=sys.stderr)
            return EXIT_USAGE
    if args.full and args.quick:
        raise ValueError("--full runs the distributions at the thesis's lengths: it cannot go with --quick")
    print(reproduce(out, progress=not args.quiet, chapters=chapters, quick=args.quick, jobs=args.jobs,
                    full=args.full, update_committed=args.update_committed, full_seeds=args.seeds or FULL_SEEDS,
                    full_points=args.points or HYPERCUBE_SAMPLES))
    return 0
