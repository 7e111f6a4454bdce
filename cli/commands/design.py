"""`twin design`: the drive loop's linear design model (§7.2), and its root locus."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from controllers.design import design_report, format_design, root_locus_figure


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.add_argument("--root-locus", metavar="FILE.png", help="also plot the root locus")
    parser.add_argument("--case", default="2", choices=["1", "2", "3"], help="the root locus's case (default 2)")


def run(args: argparse.Namespace) -> int:
    if args.root_locus is not None and Path(args.root_locus).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ValueError(f"--root-locus must name a .png, .svg or .pdf file, got {args.root_locus!r}")
    report = design_report()
    print(json.dumps(report, indent=2) if args.json else format_design(report))
    if args.root_locus:
        path = Path(args.root_locus)
        path.parent.mkdir(parents=True, exist_ok=True)
        root_locus_figure(args.case).savefig(path, dpi=120)
        print(f"root locus: {path}", file=sys.stderr)
    return 0
