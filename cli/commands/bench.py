"""`twin bench`: the twin against bare mj_step, medians over rounds."""

from __future__ import annotations

import argparse
import json
import sys

from cli.common import EXIT_USAGE
from twin.bench import as_rows, benchmark, check_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per round (default 10)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds; the figures are medians (default 3)")


def run(args: argparse.Namespace) -> int:
    try:
        check_arguments(args.seconds, args.rounds)
    except ValueError as error:
        print(f"twin bench: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    result = benchmark(args.seconds, args.rounds)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for name, value in as_rows(result):
            print(f"{name:<32} {value}")
    return 0
