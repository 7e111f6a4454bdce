"""One clock for the whole twin: physics steps, and components called at their own times.

Components declare a period (the chips every 2.048 ms, the host's behaviour loop at each
sensing round) or one-off event times (a sonar's firing and its range timer, the end of the
magnetometer's 40 ms window). The scheduler runs each callback at the physics step nearest its
time (the first step whose start is no more than half a step before it), in time order (ties in
the order they were scheduled), so a run is a pure function of its inputs and its seed. The
twin's compiled inner loop asks :meth:`Scheduler.next_due_step` where to stop for Python.

A time or period that is not a finite number is refused (a NaN at the top of the queue would
never come due and would stop time for everything behind it).
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Callable
from model.checks import finite_number

Callback = Callable[[float], None]


@dataclass(eq=False)
class _Event:
    time_s: float
    order: int
    callback: Callback
    name: str
    period_s: float | None = None
    phase_s: float = 0.0
    count: int = 0
    cancelled: bool = False
    observer: bool = False  # only watches the twin (logging): never changes what happens


class Scheduler:
    """Simulated time in physics steps of ``timestep_s``, and the events due at each."""

    def __init__(self, timestep_s: float):
        if not (math.isfinite(timestep_s) and timestep_s > 0):
            raise ValueError(f"the timestep must be a positive number of seconds, got {timestep_s}")
        self.timestep_s = timestep_s
        self.steps = 0
        self._queue: list[tuple[float, int, _Event]] = []  # (time, order, event): tuples compare fast
        self._order = itertools.count()

    @property
    def time_s(self) -> float:
        return self.steps * self.timestep_s

    def every(self, period_s: float, callback: Callback, name: str, phase_s: float = 0.0,
              observer: bool = False) -> _Event:
        """Call ``callback(t)`` at ``phase_s + k period_s`` for k = 0, 1, ... (no drift).
        An ``observer`` (a recorder) promises not to change the twin: a run is the same with or
        without it, so a condition that ends a run is never judged at its times."""
        _check_time(name, "period", period_s)
        _check_time(name, "phase", phase_s)
        if period_s <= 0:
            raise ValueError(f"{name}: the period must be positive, got {period_s} s")
        event = _Event(phase_s, next(self._order), callback, name, period_s, phase_s, observer=observer)
        heapq.heappush(self._queue, (event.time_s, event.order, event))
        return event

    def at(self, time_s: float, callback: Callback, name: str) -> _Event:
        """Call ``callback(t)`` once at ``time_s`` (now if that is past)."""
        _check_time(name, "time", time_s)
        event = _Event(max(time_s, self.time_s), next(self._order), callback, name)
        heapq.heappush(self._queue, (event.time_s, event.order, event))
        return event

    def after(self, delay_s: float, callback: Callback, name: str) -> _Event:
        _check_time(name, "delay", delay_s)
        return self.at(self.time_s + delay_s, callback, name)

    @staticmethod
    def cancel(event: _Event) -> None:
        event.cancelled = True

    def _horizon(self) -> float:
        """Events at or before this time are due at the present step (half a step on)."""
        return (self.steps + 0.5) * self.timestep_s

    def has_due(self) -> bool:
        """Whether an event is due at the present step (cheap: one comparison)."""
        queue = self._queue
        return bool(queue) and queue[0][0] <= self._horizon()

    def next_due_step(self, never: int) -> int:
        """The first step, from the present one, at which the earliest queued event is due
        (``never`` when the queue is empty): the same test as :meth:`has_due`."""
        queue = self._queue
        if not queue:
            return never
        t, dt = queue[0][0], self.timestep_s
        step = max(self.steps, math.ceil(t / dt - 0.5))
        while step > self.steps and t <= (step - 0.5) * dt:
            step -= 1
        while t > (step + 0.5) * dt:
            step += 1
        return step

    def run_due(self) -> bool:
        """Run every event whose time has come by the start of the present physics step; return
        whether any of them was more than an observer."""
        acted = False
        horizon = self._horizon()
        queue = self._queue
        while queue and queue[0][0] <= horizon:
            event = heapq.heappop(queue)[2]
            if event.cancelled:
                continue
            event.callback(event.time_s)
            acted = acted or not event.observer
            if event.period_s is not None and not event.cancelled:
                event.count += 1
                event.time_s = event.phase_s + event.count * event.period_s
                event.order = next(self._order)
                heapq.heappush(queue, (event.time_s, event.order, event))
        return acted

    def advance(self) -> None:
        self.steps += 1


def _check_time(name: str, what: str, value: float) -> None:
    if not finite_number(value):
        raise ValueError(f"{name}: the {what} must be a finite number of seconds, got {value!r}")
