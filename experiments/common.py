"""Helpers shared by the experiments (the experimenter's, not the robot's): recording a chip's
signals at its own rate, the sensing period (turning the wheels and waiting: twin/api.py steer_to)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from controllers.hctl1100 import HCTL1100
from twin.runtime import Twin


@dataclass
class ChipTrace:
    """A chip's command and actual position (counts) and the ground truth, every sample."""

    time_s: list[float] = field(default_factory=list)
    command: list[int] = field(default_factory=list)
    actual: list[int] = field(default_factory=list)
    motor_command: list[int] = field(default_factory=list)
    truth_m: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in vars(self).items()}


def trace_chip(twin: Twin, chip: HCTL1100, truth=None, start_s: float | None = None) -> ChipTrace:
    """Record ``chip`` at every sample from now (``truth()`` gives a ground-truth scalar)."""
    trace = ChipTrace()
    t0 = twin.time_s if start_s is None else start_s

    def record(t: float) -> None:
        trace.time_s.append(t - t0)
        trace.command.append(chip.command)
        trace.actual.append(chip.actual_position)
        trace.motor_command.append(chip.motor_command)
        if truth is not None:
            trace.truth_m.append(float(truth()))

    # just after the chips' own sample at the same instant (scheduled later, so run later)
    twin.scheduler.every(twin.chip_period_s, record, f"trace.{chip.name}", phase_s=twin.time_s)
    return trace


MAPPING_PERIOD_S = 0.25  # §7.3: the robot's EERUF period in the mapping runs
