"""`twin model info|export`: the model's summary, and its MJCF scenes and URDF written out."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cli.common import Parser
from cli.options import add_scene_options
from model.arenas import FLOOR_TYPES, UnknownNameError
from model.export import export_model
from model.scene import load_scene
from model.summary import format_summary, scene_summary

USER_ERRORS = (UnknownNameError,)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    commands = parser.add_subparsers(dest="model_command", required=True, parser_class=Parser)
    info = commands.add_parser("info", help="print the model's summary")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    add_scene_options(info)
    export = commands.add_parser("export", help="write the MJCF scenes and the URDF")
    export.add_argument("--out", required=True, metavar="DIR")
    export.add_argument("--floor", default="tile", metavar="NAME",
                        help=f"floor type of the scenes: {', '.join(FLOOR_TYPES)} (default: tile)")


def run(args: argparse.Namespace) -> int:
    if args.model_command == "info":
        summary = scene_summary(load_scene(args.arena, args.floor))
        print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
        return 0
    for path in export_model(Path(args.out), floor=args.floor):
        print(path)
    return 0
