"""Helpers shared by the experiments (the experimenter's, not the robot's): recording a chip's
signals at its own rate, the tyres' loads on the floor (ground truth), the sensing period
(turning the wheels and waiting: twin/api.py steer_to)."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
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
    twin.experimenter.every(twin.chip_period_s, record, f"trace.{chip.name}", phase_s=twin.time_s)
    return trace


def tyre_loads_n(twin: Twin, tyres: list[int], force: np.ndarray) -> np.ndarray:
    """The normal load (N) on each tyre geom of ``tyres`` from its contacts with the world's
    geoms (the floor), MuJoCo's contact forces (ground truth); ``force`` is scratch space (6)."""
    model, data = twin.experimenter.truth.model, twin.experimenter.truth.data
    loads = np.zeros(len(tyres))
    for i in range(data.ncon):
        contact = data.contact[i]
        for k, geom in enumerate(tyres):
            other = contact.geom2 if contact.geom1 == geom else contact.geom1 if contact.geom2 == geom else -1
            if other >= 0 and model.geom_bodyid[other] == 0:
                mujoco.mj_contactForce(model, data, i, force)
                loads[k] += force[0]  # the contact frame's first axis is its normal
    return loads


MAPPING_PERIOD_S = 0.25  # §7.3: the robot's EERUF period in the mapping runs
