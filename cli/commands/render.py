"""`twin render`: the robot, or an arena, off-screen to a PNG."""

from __future__ import annotations

import argparse
from pathlib import Path

from cli.options import add_scene_options
from model.arenas import UnknownNameError
from model.scene import load_scene
from twin.render import VIEWS, RenderError, render_frame, save_png

USER_ERRORS = (UnknownNameError,)
FAILURES = (RenderError,)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="FILE.png")
    add_scene_options(parser)
    parser.add_argument("--view", default="robot", metavar="VIEW", help="robot (default) or arena")
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=720)


def run(args: argparse.Namespace) -> int:
    if args.view not in VIEWS:
        raise UnknownNameError(f"unknown view {args.view!r}; known views: {', '.join(VIEWS)}")
    if Path(args.out).suffix.lower() != ".png":
        raise ValueError(f"--out must name a .png file, got {args.out!r}")
    scene = load_scene(args.arena, args.floor)
    print(save_png(render_frame(scene, width=args.width, height=args.height, view=args.view), Path(args.out)))
    return 0
