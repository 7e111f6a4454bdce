"""Subscriptions: how the twin tells whoever listens (the recorder, an experiment's counter)
what happened, without them reaching into the component that made it.

A :class:`Subscription` is one kind of event (a sensing round, a sonar reading and EERUF's
verdict, the magnetometer's counts); listeners are called in the order they subscribed, after
the twin's own use of the event, so subscribing never changes a run.
"""

from __future__ import annotations

from typing import Callable


class Subscription:
    """Listeners of one kind of event, called in the order they subscribed.

    Parameters
    ----------
    what : str
        What the event is, for the docstrings and errors of the face that offers it.
    """

    __slots__ = ("what", "_listeners")

    def __init__(self, what: str):
        self.what = what
        self._listeners: list[Callable[..., None]] = []

    def subscribe(self, listener: Callable[..., None]) -> None:
        """Call ``listener(*event)`` at every event from now on.

        Parameters
        ----------
        listener : callable
            Called with the event's values (see the face's documentation of this
            subscription); it must not change the twin.
        """
        if not callable(listener):
            raise TypeError(f"a listener of {self.what} must be callable, got {listener!r}")
        self._listeners.append(listener)

    def publish(self, *event) -> None:
        """Hand ``event`` to every listener (the twin's own call)."""
        for listener in self._listeners:
            listener(*event)

    def __len__(self) -> int:
        return len(self._listeners)
