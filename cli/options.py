"""Options several commands take that name the model's choices (arenas, floors)."""

from __future__ import annotations

import argparse

from model.arenas import ARENAS, FLOOR_TYPES


def add_scene_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--arena", default="open", metavar="NAME",
                        help=f"environment: {', '.join(ARENAS)} (default: open)")
    parser.add_argument("--floor", default="tile", metavar="NAME",
                        help=f"floor type: {', '.join(FLOOR_TYPES)} (default: tile)")
