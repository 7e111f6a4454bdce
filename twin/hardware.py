"""The bench's face of the twin (``twin.hardware``): what an experimenter may command or read
on the real electronics.

The two HCTL-1100s at register level and through the host's driver API (the chapter-7
experiments and the calibration run no robot software and command them as a bench would),
EERUF's sensing switched on and off with its rounds to subscribe to, the head stepper's
output register with the infrared pair at its limit, the magnetometer's counters, and the
chips' signals to subscribe to (both subscriptions are channels of the twin's bus,
twin/events.py). The
robot's software gets ``twin.robot`` (twin/robot.py); the truth is ``twin.experimenter``'s
(twin/experimenter.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

from controllers.head_stepper import HeadStepperDriver
from controllers.hctl1100 import HCTL1100
from controllers.host_api import MotionController
from twin.events import CHIP_SIGNALS, ROUNDS, EventBus, Subscription

if TYPE_CHECKING:
    from twin.runtime import Twin
    from twin.sensors.eeruf import EERUF


class Sensing:
    """EERUF's sensing runs (§7.3, twin/sensors/eeruf.py): switched on and off by the
    experimenter; its parameters are ``TwinConfig.eeruf``'s.

    Attributes
    ----------
    rounds : Subscription
        Each completed sensing round: ``listener(sensing_round)``, after the host has had it
        (the bus's ROUNDS topic, twin/events.py).
    """

    __slots__ = ("_eeruf", "rounds")

    def __init__(self, eeruf: "EERUF", bus: EventBus):
        self._eeruf = eeruf
        self.rounds: Subscription = bus[ROUNDS]

    def start(self, rounds: int | None = None) -> None:
        """Start a sensing run of ``rounds`` rounds (None: until :meth:`stop`); a run already
        going is refused."""
        self._eeruf.start(rounds)

    def stop(self) -> None:
        """Stop the sensing run (nothing if none is going)."""
        self._eeruf.stop()

    @property
    def running(self) -> bool:
        """Whether a sensing run is going."""
        return self._eeruf.running

    @property
    def rounds_done(self) -> int:
        """The sensing rounds completed since the twin was made."""
        return self._eeruf.rounds_done


class Head:
    """The head stepper's output register (§6.3, §6.4.9) and the infrared pair at the end of the
    head's travel: what the magnetometer sweep homes and steps the head with."""

    __slots__ = ("_driver", "_at_limit")

    def __init__(self, driver: HeadStepperDriver, at_limit: Callable[[], bool]):
        self._driver, self._at_limit = driver, at_limit

    def step(self, direction: int) -> None:
        """One full step now: +1 anticlockwise (head angle increasing), -1 clockwise."""
        self._driver.step(direction)

    def energise(self) -> None:
        """Power the phases of the present step (hold the head)."""
        self._driver.energise()

    def release(self) -> None:
        """All phases off (the stepper off while the magnetometer reads, §7.4)."""
        self._driver.release()

    @property
    def step_index(self) -> int:
        """The head's position in full steps as the software counts them."""
        return self._driver.step_index

    @step_index.setter
    def step_index(self, steps: int) -> None:
        """Set the software's count (its zero at the limit, once homed)."""
        self._driver.step_index = steps

    def at_limit(self) -> bool:
        """Whether the infrared pair at the head's clockwise end of travel sees the head."""
        return self._at_limit()


class Hardware:
    """The bench's electronics (``twin.hardware``).

    Parameters
    ----------
    twin : Twin
        The twin whose electronics these are; made by the twin itself.

    Attributes
    ----------
    drive, steering : MotionController
        The two chips through the host's driver API (controllers/host_api.py).
    drive_chip, steer_chip : HCTL1100
        The two chips at register level (``write``, ``read``, ``command``, ``actual_position``).
    sensing : Sensing
        EERUF's sensing runs and their rounds.
    head : Head
        The head stepper's register and its limit sensor.
    chip_signals : Subscription
        Both chips' signals while a recording asks the twin to note them:
        ``listener(times_s, rows)``, a batch at a time (the bus's CHIP_SIGNALS topic).
    """

    __slots__ = ("_twin", "drive", "steering", "drive_chip", "steer_chip", "sensing", "head", "chip_signals")

    def __init__(self, twin: "Twin", drive: MotionController, steering: MotionController, sensing: Sensing,
                 head: Head, bus: EventBus):
        self._twin = twin
        self.drive, self.steering = drive, steering
        self.drive_chip: HCTL1100 = drive.chip
        self.steer_chip: HCTL1100 = steering.chip
        self.sensing, self.head = sensing, head
        self.chip_signals: Subscription = bus[CHIP_SIGNALS]

    def read_magnetometer(self, on_counts: Callable[[int, int], None]) -> None:
        """Start the magnetometer's 0.04 s counting window; ``on_counts(a, b)`` when it closes
        (§6.4.7)."""
        self._twin._read_magnetometer(on_counts)
