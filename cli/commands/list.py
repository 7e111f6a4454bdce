"""`twin list`: the experiments, each with its one-line summary."""

from __future__ import annotations

import argparse

from experiments.registry import SUITE


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options."""


def run(args: argparse.Namespace) -> int:
    width = max(len(name) for name in SUITE.names())
    for experiment in SUITE:
        print(f"{experiment.name:<{width}}  {experiment.summary}")
    return 0
