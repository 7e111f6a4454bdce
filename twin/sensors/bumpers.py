"""The eight collision plates on microswitches (§6.4.8): touch forces from the physics, switch
bits latched in the collision register until software resets them."""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.compiled import new_record, njit, record_property
from model.checks import finite_number
from model.thesis import SONAR_COUNT

MICROSWITCH_FORCE_N = 1.0  # CHOSEN: operating force of a small lever microswitch


def bumpers_record(count: int) -> np.dtype:
    """The bumpers' record: the switches' operating force, the collision register (bit k:
    bumper k + 1) and the touch sensors' addresses in ``sensordata``, one per plate."""
    return np.dtype([("threshold_n", np.float64), ("register", np.int64), ("sensor_addresses", np.int64, (count,))])


@njit(cache=True)
def poll_bumpers(bumpers, sensordata) -> int:
    """Latch the microswitches whose touch force exceeds the threshold into the collision
    register of the bumpers' record; return the bits newly set (they raise the interrupt)."""
    pressed = 0
    addresses = bumpers.sensor_addresses
    for b in range(addresses.shape[0]):
        if sensordata[addresses[b]] > bumpers.threshold_n:
            pressed |= 1 << b
    new = pressed & ~bumpers.register
    bumpers.register |= pressed
    return new


def _force(value) -> None:
    if not finite_number(value) or value <= 0:
        raise ValueError(f"Bumpers.threshold_n must be a positive number of newtons, got {value!r}")


class Bumpers:
    """The switches and the collision register; a view over :attr:`record`
    (:func:`bumpers_record`), which the twin's compiled loop polls with the same
    :func:`poll_bumpers` as :meth:`poll`."""

    threshold_n = record_property("threshold_n", float, "the switches' operating force (N)", _force)
    register = record_property("register", int, "the collision register (bit k: bumper k + 1)")

    def __init__(self, model: mujoco.MjModel, count: int = SONAR_COUNT, threshold_n: float = MICROSWITCH_FORCE_N):
        self.record = new_record(bumpers_record(count))
        self.record["sensor_addresses"] = [int(model.sensor_adr[model.sensor(f"bumper_{n}").id])
                                           for n in range(1, count + 1)]
        self.threshold_n = threshold_n

    @property
    def sensor_addresses(self) -> np.ndarray:
        """The plates' touch sensors in ``sensordata`` (fixed by the model)."""
        return self.record["sensor_addresses"].copy()

    def poll(self, data: mujoco.MjData) -> int:
        """Latch the pressed switches; return the bits newly set (they raise the interrupt)."""
        return int(poll_bumpers(self.record, data.sensordata))

    def reset(self, bits: int = 0xFF) -> None:
        """Software resets latched bits."""
        self.register &= ~bits
