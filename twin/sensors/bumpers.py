"""The eight collision plates on microswitches (§6.4.8): touch forces from the physics, switch
bits latched in the collision register until software resets them."""

from __future__ import annotations

import mujoco
import numpy as np

from twin.inner_loop import FP_BUMP_THRESHOLD, FP_SIZE, IP_BUMPER_ADR, IP_BUMPERS, poll_bumpers

MICROSWITCH_FORCE_N = 1.0  # CHOSEN: operating force of a small lever microswitch


class Bumpers:
    """The switches and the collision register (``state[0]``, bit k: bumper k + 1); the twin's
    compiled loop polls them with the same :func:`twin.inner_loop.poll_bumpers` as :meth:`poll`."""

    def __init__(self, model: mujoco.MjModel, count: int = 8, threshold_n: float = MICROSWITCH_FORCE_N):
        self.sensor_addresses = np.array([int(model.sensor_adr[model.sensor(f"bumper_{n}").id])
                                          for n in range(1, count + 1)], dtype=np.int64)
        self.threshold_n = threshold_n
        self.state = np.zeros(1, dtype=np.int64)
        self._fp = np.zeros(FP_SIZE)
        self._fp[FP_BUMP_THRESHOLD] = threshold_n
        self._ip = np.zeros(IP_BUMPER_ADR + count, dtype=np.int64)
        self._ip[IP_BUMPERS] = count
        self._ip[IP_BUMPER_ADR:] = self.sensor_addresses

    @property
    def register(self) -> int:
        return int(self.state[0])

    @register.setter
    def register(self, value: int) -> None:
        self.state[0] = value

    def poll(self, data: mujoco.MjData) -> int:
        """Latch the pressed switches; return the bits newly set (they raise the interrupt)."""
        return int(poll_bumpers(data.sensordata, self._fp, self._ip, self.state))

    def reset(self, bits: int = 0xFF) -> None:
        """Software resets latched bits."""
        self.register &= ~bits
