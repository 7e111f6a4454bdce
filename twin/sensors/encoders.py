"""Quadrature encoders, quantised as the hardware counts, and the infrared pair at the head's
limit (§6.3, §6.4.3-4, sensors.md). The wheel-angle index (robot.md) is not modelled: nothing
in the twin reads it (the steering starts aligned at home, or by the steering chip's Align)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from controllers.compiled import new_record, njit, record_property
from model.params import RobotParams

HEAD_LIMIT_MARGIN_RAD = math.radians(0.5)  # CHOSEN: the limit plate interrupts the beam this far from the stop

# The two encoders' record: counts per radian of each shaft and the shaft's joint in qpos.
ENCODERS_RECORD = np.dtype([("odometry_counts_per_rad", np.float64), ("steering_counts_per_rad", np.float64),
                            ("odometry_address", np.int64), ("steering_address", np.int64)])


@njit(cache=True)
def encoder_counts(angle_rad: float, counts_per_rad: float) -> int:
    """A quadrature encoder's running count at a shaft angle (the counts below it)."""
    return int(math.floor(angle_rad * counts_per_rad))


@njit(cache=True)
def odometry_count(encoders, qpos) -> int:
    """The odometry wheel's encoder count (the encoders' record ``encoders``)."""
    return encoder_counts(qpos[encoders.odometry_address], encoders.odometry_counts_per_rad)


@njit(cache=True)
def steering_count(encoders, qpos) -> int:
    """The steering stepper shaft's encoder count."""
    return encoder_counts(qpos[encoders.steering_address], encoders.steering_counts_per_rad)


class Encoders:
    """Reads the odometry, steering and head joints as the robot's sensors see them; a view over
    :attr:`record` (:data:`ENCODERS_RECORD`), which the twin's compiled loop reads with the same
    :func:`odometry_count` and :func:`steering_count`."""

    odometry_counts_per_rad = record_property("odometry_counts_per_rad", float,
                                              "the odometry encoder's counts per radian of its wheel")
    steering_counts_per_rad = record_property("steering_counts_per_rad", float,
                                              "the steering encoder's counts per radian of the stepper shaft")

    def __init__(self, model: mujoco.MjModel, params: RobotParams):
        adr = lambda name: int(model.joint(name).qposadr[0])  # noqa: E731
        self.record = new_record(ENCODERS_RECORD)
        self.record["odometry_address"], self.record["steering_address"] = adr("odometry_wheel"), adr("steer_motor")
        self._head = adr("head")
        self.odometry_counts_per_rad = params.odometry.encoder_counts_per_rev / (2 * math.pi)
        self.steering_counts_per_rad = params.steering.encoder_counts_per_rev / (2 * math.pi)
        self.head_lower_limit = -math.radians(params.head.range_deg) / 2

    def odometry_counts(self, data: mujoco.MjData) -> int:
        """500 slots in quadrature: 2000 counts a revolution of the odometry wheel."""
        return int(odometry_count(self.record, data.qpos))

    def steering_counts(self, data: mujoco.MjData) -> int:
        """360 slots in quadrature on the stepper shaft: 1440 counts a revolution."""
        return int(steering_count(self.record, data.qpos))

    def head_at_limit(self, data: mujoco.MjData) -> bool:
        """The IR pair at the head's limit of rotation (its clockwise end)."""
        return data.qpos[self._head] <= self.head_lower_limit + HEAD_LIMIT_MARGIN_RAD
