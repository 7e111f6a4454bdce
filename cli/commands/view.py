"""`twin view`: a recording in Rerun's viewer (its web viewer without a display)."""

from __future__ import annotations

import argparse
from pathlib import Path

from twin.viewer import DEFAULT_WEB_PORT, ViewerError, view

FAILURES = (ViewerError,)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE.rrd")
    parser.add_argument("--web", action="store_true",
                        help="serve it in Rerun's web viewer on 127.0.0.1 and print the address")
    parser.add_argument("--port", type=int, default=None,
                        help=f"the web viewer's port (default {DEFAULT_WEB_PORT}, or a free one if that is taken)")


def run(args: argparse.Namespace) -> int:
    if args.port is not None and not 1 <= args.port <= 65535:
        raise ValueError(f"--port must be a TCP port (1..65535), got {args.port}")
    return view(Path(args.file), web=args.web, web_port=args.port)
