"""The eight collision plates on microswitches (§6.4.8): touch forces from the physics, switch
bits latched in the collision register until software resets them."""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.compiled import njit

MICROSWITCH_FORCE_N = 1.0  # CHOSEN: operating force of a small lever microswitch


@njit(cache=True)
def poll_bumpers(sensordata, addresses, threshold_n: float, state) -> int:
    """Latch the microswitches whose touch force exceeds the threshold into the collision
    register ``state[0]``; return the bits newly set (they raise the interrupt)."""
    pressed = 0
    for b in range(addresses.shape[0]):
        if sensordata[addresses[b]] > threshold_n:
            pressed |= 1 << b
    new = pressed & ~state[0]
    state[0] |= pressed
    return new


class Bumpers:
    """The switches and the collision register (``state[0]``, bit k: bumper k + 1); the twin's
    compiled loop polls them with the same :func:`poll_bumpers` as :meth:`poll`."""

    def __init__(self, model: mujoco.MjModel, count: int = 8, threshold_n: float = MICROSWITCH_FORCE_N):
        self.sensor_addresses = np.array([int(model.sensor_adr[model.sensor(f"bumper_{n}").id])
                                          for n in range(1, count + 1)], dtype=np.int64)
        self.threshold_n = threshold_n
        self.state = np.zeros(1, dtype=np.int64)

    @property
    def register(self) -> int:
        return int(self.state[0])

    @register.setter
    def register(self, value: int) -> None:
        self.state[0] = value

    def poll(self, data: mujoco.MjData) -> int:
        """Latch the pressed switches; return the bits newly set (they raise the interrupt)."""
        return int(poll_bumpers(data.sensordata, self.sensor_addresses, self.threshold_n, self.state))

    def reset(self, bits: int = 0xFF) -> None:
        """Software resets latched bits."""
        self.register &= ~bits
