"""Add a sensor of your own to the twin: one class and one configuration entry, recorded to Rerun.

The sensor is a rate gyro on the sonar head (not part of the 1996 robot): the head's rate of
turn in the world, sampled at its own update interval with white noise from its own seeded
generator. It is added through ``TwinConfig.extra_components`` without editing ``Twin``; its
samples go out on the twin's event bus and into the recording under its topic's ``series``
(twin/README.md, "Components and the event bus"). tests/test_components.py checks it.

    python examples/add_a_sensor.py [--record add_a_sensor.rrd] [--steps 40]
"""

from __future__ import annotations

import argparse
import functools
import math

from twin.components import Assembly, PeriodicSensor
from twin.events import Topic
from twin.recording import Recorder
from twin.runtime import Twin, TwinConfig

PERIOD_S = 0.004096  # four physics steps
NOISE_RAD_S = 0.02  # CHOSEN for the example: a hobby MEMS gyro's noise over its bandwidth


class HeadRateGyro(PeriodicSensor):
    """A rate gyro on the sonar head, its axis the head's (vertical): the head's rate of turn in
    the world (rad/s, anticlockwise positive), sampled every ``period_s`` with white noise of
    ``noise_rad_s`` (its own seeded generator)."""

    def __init__(self, period_s: float = PERIOD_S, noise_rad_s: float = NOISE_RAD_S):
        topic = Topic("head_gyro", ("rate_rad_s",), "the head's rate of turn in the world (rad/s)",
                      series="/signals/head_gyro")
        super().__init__("head_gyro", topic, period_s)
        self.noise_rad_s = noise_rad_s

    def bind(self, assembly: Assembly) -> None:
        super().bind(assembly)
        model = assembly.model
        self._data = assembly.data
        self._chassis_z = int(model.joint("root").dofadr[0]) + 5  # the free joint's turn rate, chassis frame
        self._head = int(model.joint("head").dofadr[0])  # the head's hinge on the chassis, about its z
        self._noise = assembly.rng(self)

    def sample(self, t: float) -> tuple[float]:
        qvel = self._data.qvel
        return (float(qvel[self._chassis_z] + qvel[self._head]) + self.noise_rad_s * self._noise.standard_normal(),)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", default="add_a_sensor.rrd", help="the Rerun recording (.rrd) to write")
    parser.add_argument("--steps", type=int, default=40, help="head stepper steps to turn (0.75 degrees each)")
    args = parser.parse_args()
    gyro = functools.partial(HeadRateGyro, period_s=PERIOD_S, noise_rad_s=NOISE_RAD_S)
    twin = Twin(TwinConfig(arena="rectangle-circle", extra_components=(gyro,)))  # the one configuration entry
    recorder = Recorder(twin, args.record, "add_a_sensor")
    samples: list[tuple[float, float]] = []
    twin.experimenter.bus["head_gyro"].subscribe(lambda rate: samples.append((twin.time_s, rate)))
    start = twin.experimenter.truth.head_world_angle
    twin.robot.step_head(args.steps)
    twin.run_for(0.8)
    recorder.close()
    turned = twin.experimenter.truth.head_world_angle - start
    integrated = sum(0.5 * (a[1] + b[1]) * (b[0] - a[0]) for a, b in zip(samples, samples[1:]))
    print(f"{len(samples)} gyro samples every {PERIOD_S * 1e3:.3f} ms; integrated: {math.degrees(integrated):.2f} "
          f"degrees, the head turned {math.degrees(turned):.2f} degrees (truth); recorded to {args.record} "
          "under /signals/head_gyro")


if __name__ == "__main__":
    main()
