"""The twin's event bus: named, typed topics, and who listens to them.

A component that has something to tell (EERUF's sensing rounds, a sonar reading and its verdict,
the magnetometer's counts, the chips' signals, a sensor a user adds) publishes it on a
:class:`Topic` of the twin's :class:`EventBus`; the recorder (twin/recording.py), an experiment
or an environment subscribes to it, without reaching into the component that made it. A topic
names its event's values (``fields``) and their types (its type parameters); one that declares a
``series`` (an entity path) is recorded by the recorder as one scalar time series per field,
with no code of the recorder's own. Listeners are called in the order they subscribed, after
the twin's own use of the event, so subscribing never changes a run.

The faces offer the built-in topics' channels under their old names (``twin.hardware.sensing.
rounds``, ``twin.hardware.chip_signals``, ``twin.experimenter.readings``, ``twin.experimenter.
magnetometer_counts``) and the whole bus (``twin.experimenter.bus``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Generic, TypeVarTuple, Unpack

import numpy as np

if TYPE_CHECKING:
    from twin.sensors.eeruf import SensingRound
    from twin.sensors.sonar import SonarReading

Ts = TypeVarTuple("Ts")


@dataclass(frozen=True)
class Topic(Generic[Unpack[Ts]]):
    """One kind of event on the bus: its name, its values and how it is recorded.

    Parameters
    ----------
    name : str
        Unique on a twin's bus (``"rounds"``, ``"head_gyro"``).
    fields : tuple of str
        The event's values, in the order they are published and handed to a listener.
    what : str
        What the event is, for documentation and errors.
    series : str or None
        An entity path (``"/signals/head_gyro"``): the recorder logs each field as a scalar time
        series ``<series>/<field>`` on the ``sim_time`` timeline (every field a number). None:
        the recorder records the topic by its own code, or not at all.
    """

    name: str
    fields: tuple[str, ...]
    what: str
    series: str | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name):
            raise ValueError(f"a topic's name must be a non-empty string, got {self.name!r}")
        if not (isinstance(self.fields, tuple) and self.fields and all(isinstance(f, str) and f for f in self.fields)):
            raise ValueError(f"topic {self.name!r}: fields must be a non-empty tuple of names, got {self.fields!r}")
        if self.series is not None and not (isinstance(self.series, str) and self.series.startswith("/")
                                            and self.series.strip("/")):
            raise ValueError(f"topic {self.name!r}: series must be an entity path such as '/signals/{self.name}', "
                             f"got {self.series!r}")


ROUNDS: Topic[SensingRound] = Topic("rounds", ("sensing_round",), "EERUF's sensing rounds, after the host has had each")
READINGS: Topic[SonarReading, bool | None] = Topic(
    "readings", ("reading", "accepted"), "each sonar reading with EERUF's verdict (None: its first, unjudged)")
MAGNETOMETER_COUNTS: Topic[int, int] = Topic(
    "magnetometer_counts", ("count_a", "count_b"), "the magnetometer's counts as each 40 ms window closes")
CHIP_SIGNALS: Topic[np.ndarray, np.ndarray] = Topic(
    "chip_signals", ("times_s", "rows"),
    "both chips' signals as the compiled loop noted them (Twin.log_chip_signals): the times (s) and the rows "
    "(twin.inner_loop.SIGNAL_ROW), a batch at a time")


class Subscription(Generic[Unpack[Ts]]):
    """The listeners of one topic, called in the order they subscribed.

    Parameters
    ----------
    topic : Topic
        The topic whose events these listeners hear.
    """

    __slots__ = ("topic", "_listeners")

    def __init__(self, topic: Topic[Unpack[Ts]]):
        self.topic = topic
        self._listeners: list[Callable[[Unpack[Ts]], None]] = []

    def subscribe(self, listener: Callable[[Unpack[Ts]], None]) -> None:
        """Call ``listener(*event)`` at every event from now on.

        Parameters
        ----------
        listener : callable
            Called with the event's values (the topic's ``fields``); it must not change the twin.
        """
        if not callable(listener):
            raise TypeError(f"a listener of {self.topic.what} must be callable, got {listener!r}")
        self._listeners.append(listener)

    def unsubscribe(self, listener: Callable[[Unpack[Ts]], None]) -> None:
        """Stop calling ``listener`` (nothing if it is not subscribed)."""
        if listener in self._listeners:
            self._listeners.remove(listener)

    def publish(self, *event: Unpack[Ts]) -> None:
        """Hand ``event`` to every listener (the publishing component's call)."""
        for listener in self._listeners:
            listener(*event)

    def __len__(self) -> int:
        return len(self._listeners)


class EventBus:
    """A twin's topics by name, each with its listeners (:class:`Subscription`)."""

    __slots__ = ("_channels",)

    def __init__(self) -> None:
        self._channels: dict[str, Subscription] = {}

    def declare(self, topic: Topic[Unpack[Ts]]) -> Subscription[Unpack[Ts]]:
        """Add ``topic`` to the bus and return its channel; a second topic of the same name is
        refused (two components publishing under one name)."""
        if not isinstance(topic, Topic):
            raise TypeError(f"the bus takes Topics, got {topic!r}")
        if topic.name in self._channels:
            raise ValueError(f"the bus already has a topic {topic.name!r}: give the second one another name")
        channel = self._channels[topic.name] = Subscription(topic)
        return channel

    def __getitem__(self, topic: Topic[Unpack[Ts]] | str) -> Subscription[Unpack[Ts]]:
        """The channel of a declared topic (by the topic or its name)."""
        name = topic.name if isinstance(topic, Topic) else topic
        if name not in self._channels:
            raise KeyError(f"no topic {name!r} on this twin's bus; it has: {', '.join(self._channels)}")
        return self._channels[name]

    def __contains__(self, topic: Topic | str) -> bool:
        return (topic.name if isinstance(topic, Topic) else topic) in self._channels

    @property
    def topics(self) -> tuple[Topic, ...]:
        """The declared topics, in the order they were declared."""
        return tuple(channel.topic for channel in self._channels.values())
