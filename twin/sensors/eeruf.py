"""Error Eliminating Rapid Ultrasonic Firing (Borenstein and Koren; §6.4.5, §7.3, sensors.md).

The sensors fire at fixed delays from the start of a repeating period, the delays alternating
between periods "a" and "b" (the thesis's table, scaled with the period); a reading that changes
between consecutive periods by more than the robot's motion explains is crosstalk and is
rejected. A sensing run: power up and settle for a period, fire one round per period, fire
nothing in the penultimate period so late echoes die, power down at the last; the period counter
is loaded with the number of rounds plus two.

Each firing opens that sensor's listening window (its range timer, up to the 10.5 m maximum
range); the echoes heard there come from the physics: its own burst and every other burst
that reaches it while it listens (twin/sensors/sonar.py). The windows of a round are read when
the round closes, in the order their timers ran out (the same readings as reading each at its
own end: see ``EERUF._close_windows``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from controllers.compiled import new_record, record_array
from model.checks import finite_number
from model.thesis import SONAR_COUNT
from twin.scheduler import Scheduler
from twin.sensors.sonar import ArrivalStore, SonarArray, SonarReading
from twin.sensors.sonar_kernels import (FIRED_ROW, FIRING_RECORD, FIRING_ROW, Firing, StoreArrays, Sonar, fire_due,
                                        queue_round)

# sensors.md: T_lag, T_wait,a, T_wait,b (ms) for sensors 1..8, at the 200 ms reference period.
REFERENCE_PERIOD_S = 0.200
LAG_MS = (0, 25, 50, 75, 100, 125, 150, 175)
WAIT_A_MS = (24, 24, 24, 24, 24, 24, 24, 24)
WAIT_B_MS = (18, 12, 6, 0, 20, 14, 8, 2)


def fire_offsets_s(period_s: float, phase: str, lags: bool = True) -> np.ndarray:
    """Firing times within a period for phase "a" or "b", scaled by ``period_s`` (sensors.md).
    ``lags=False`` fires at the wait times only (the crosstalk tests of §7.3b)."""
    wait = WAIT_A_MS if phase == "a" else WAIT_B_MS
    lag = LAG_MS if lags else (0,) * len(LAG_MS)
    return (np.asarray(lag) + np.asarray(wait)) * 1e-3 * period_s / REFERENCE_PERIOD_S


@dataclass(frozen=True)
class EERUFParams:
    period_s: float = 0.200  # sensors.md: 200 ms default (the robot used 250 ms)
    mode: str = "long"
    # CHOSEN: the largest change between consecutive readings of a sensor that is not
    # crosstalk, once the motion is compensated: the sonar's accuracy plus a margin.
    rejection_threshold_m: float = 0.02
    compensate_velocity: bool = True
    lags: bool = True
    sensors: tuple[int, ...] = tuple(range(SONAR_COUNT))

    def __post_init__(self) -> None:
        for name in ("period_s", "rejection_threshold_m"):
            value = getattr(self, name)
            if not finite_number(value) or value <= 0:
                raise ValueError(f"EERUFParams.{name} must be a positive number, got {value!r}")
        if self.period_s < 0.05:
            raise ValueError(f"EERUF period {self.period_s} s is too short for the 61 ms range timer")
        if self.mode not in ("long", "short"):
            raise ValueError(f"sonar mode must be 'long' or 'short', got {self.mode!r}")
        sensors = tuple(self.sensors)
        if not sensors or len(set(sensors)) != len(sensors) or \
                not all(isinstance(k, int) and not isinstance(k, bool) and 0 <= k < SONAR_COUNT for k in sensors):
            raise ValueError(f"EERUFParams.sensors must be distinct sensor numbers 0 to {SONAR_COUNT - 1}, "
                             f"got {self.sensors!r}")


@dataclass
class SensingRound:
    """One EERUF round: eight ranges with a confidence each (the robot's own information)."""

    index: int
    phase: str
    time_s: float  # when the round's last range timer ran out
    ranges_m: list[float | None]
    valid: list[bool]
    raw: list[SonarReading] = field(repr=False, default_factory=list)


class FiringQueue:
    """The firings EERUF has scheduled, for the compiled :func:`twin.sensors.sonar_kernels.fire_due`
    to make at their times (the twin's inner loop runs it every physics step; :meth:`EERUF.fire_due`
    runs it for a rig without physics), the log of those made (time, sensor, round, the host's x
    and y, the sensor's axis), which EERUF takes back, and each sensor's recent and scheduled
    firing times, which say who listens to a burst. :attr:`arrays` is what the kernel reads
    (``sonar_kernels.Firing``; its record, :attr:`record`, the queue's head and tail and the
    host's pose estimate)."""

    def __init__(self, sensors: int = SONAR_COUNT, capacity: int = 64):
        self.record = new_record(FIRING_RECORD)
        self.arrays = Firing(record_array(self.record), np.zeros(capacity, dtype=FIRING_ROW),
                             np.zeros(capacity, dtype=FIRED_ROW), np.full((sensors, 3), -np.inf))

    @property
    def pending(self) -> int:
        return int(self.record["tail"] - self.record["head"])

    @property
    def fire_times(self) -> np.ndarray:
        """Each sensor's last three firing times (s; -inf: none yet)."""
        return self.arrays.fire_times

    def queue_round(self, start_s: float, offsets: np.ndarray, sensors: np.ndarray, order: np.ndarray,
                    round_index: int) -> None:
        """Queue a round's firings after those queued already: sensor ``sensors[j]`` at
        ``start_s + offsets[j]``, in the order ``order`` (by time), and note them in each
        sensor's firing times (the compiled :func:`twin.sensors.sonar_kernels.queue_round`)."""
        need = self.pending + len(order)
        if need > len(self.arrays.queue):
            capacity = 2 * need
            grown = np.zeros(capacity, dtype=FIRING_ROW)
            head = int(self.record["head"])
            grown[:self.pending] = self.arrays.queue[head:head + self.pending]
            self.arrays = Firing(self.arrays.state, grown, np.zeros(capacity, dtype=FIRED_ROW), self.arrays.fire_times)
            self.record["head"], self.record["tail"] = 0, need - len(order)
        queue_round(self.arrays, start_s, offsets, sensors, order, round_index)

    def take_log(self) -> list[tuple[float, int, int, float, float, float]]:
        """The firings made since the last call, as (time, sensor, round, x, y, axis) in the
        order made (the log's rows, FIRED_ROW)."""
        n = int(self.record["logged"])
        if n == 0:
            return []
        rows = self.arrays.log[:n].tolist()
        self.record["logged"] = 0
        return rows


VelocityProvider = Callable[[], tuple[float, float]]  # the host's estimate, world (odometric) frame
AxisProvider = Callable[[int], float]  # a sensor's axis angle in the odometric frame (host's estimate)


class EERUF:
    """Runs sensing on the scheduler; calls ``on_round`` after each completed round."""

    def __init__(self, scheduler: Scheduler, sonar: SonarArray, data_provider, params: EERUFParams,
                 velocity: VelocityProvider, axis_angle: AxisProvider, on_round: Callable[[SensingRound], None],
                 on_reading: Callable[[SonarReading, bool | None], None] | None = None,
                 note_poses: bool = False):
        """The firings are made by the compiled ``fire_due`` from :attr:`queue`: the twin's loop
        runs it (and calls :meth:`take_fired` after), a rig without physics calls
        :meth:`fire_due`."""
        self.scheduler = scheduler
        self.sonar = sonar
        self.data = data_provider
        self.params = params
        self.velocity = velocity
        self.axis_angle = axis_angle
        self.on_round = on_round
        self.on_reading = on_reading
        self.note_poses = note_poses
        self._arrivals = ArrivalStore()
        self.queue = FiringQueue(len(sonar.site_ids))
        self._sensor_index = np.asarray(params.sensors, dtype=np.int64)
        self._previous: dict[int, SonarReading] = {}
        self._round_readings: dict[int, list[SonarReading]] = {}
        # the firings made whose rounds are still open: (time, sensor, round, x, y, axis), as made
        self._fired_rows: list[tuple[float, int, int, float, float, float]] = []
        # each phase's firing offsets of the sensors fired, the order they fire in (by time, ties
        # in the sensors' order: the order of a period's times, which only add the same start)
        # and the last of them (the parameters are fixed)
        self._offsets = {phase: fire_offsets_s(params.period_s, phase, params.lags)[self._sensor_index]
                         for phase in ("a", "b")}
        self._firing_order = {phase: np.argsort(offsets, kind="stable") for phase, offsets in self._offsets.items()}
        self._last_offset = {phase: float(offsets.max()) for phase, offsets in self._offsets.items()}
        self.rounds_done = 0
        self.running = False
        self.fired = 0
        self._arrivals_per_burst = len(sonar.rays.theta) * len(sonar.site_ids) * sonar.arrivals_per_ray_and_receiver

    # ---------------------------------------------------------------- sequencing

    def start(self, rounds: int | None = None) -> None:
        """A sensing run of ``rounds`` rounds (None: continuous until :meth:`stop`)."""
        if self.running:
            raise RuntimeError("a sensing run is already going")
        self.running = True
        self._previous.clear()
        period = self.params.period_s
        t0 = self.scheduler.time_s
        total = None if rounds is None else rounds + 2  # the period counter: rounds plus two
        self._total_periods = total
        self._period_event = self.scheduler.every(period, self._period_start, "eeruf.period", phase_s=t0)
        self._start_time = t0

    def stop(self) -> None:
        if self.running:
            Scheduler.cancel(self._period_event)
            self.running = False

    def _period_start(self, t: float) -> None:
        k = round((t - self._start_time) / self.params.period_s)
        if k == 0:
            return  # sensors powered up, settling
        if self._total_periods is not None and k >= self._total_periods - 1:
            if k >= self._total_periods:
                self.stop()
            return  # the penultimate period fires nothing; the last powers down
        round_index = k - 1
        phase = "a" if round_index % 2 == 0 else "b"
        self._round_readings[round_index] = []
        # the last three firings of each sensor (enough to know who listens) take the new ones
        self.queue.queue_round(t, self._offsets[phase], self._sensor_index, self._firing_order[phase], round_index)
        # The round is complete when the last of its range timers has run out.
        last = t + self._last_offset[phase] + self.sonar.params.max_time_s
        self.scheduler.at(last + 1e-6, lambda te, r=round_index, ph=phase: self._close_round(te, r, ph), "eeruf.round")

    # ------------------------------------------------------------------- firing

    def kernel_arguments(self) -> tuple[Firing, Sonar, StoreArrays]:
        """What the compiled ``fire_due`` reads besides the model: the firing queue, the sonar
        and the arrival store, which is first given room for every queued burst (so its arrays
        may be new)."""
        self._arrivals.reserve(max(1, self.queue.pending) * self._arrivals_per_burst)
        return self.queue.arrays, self.sonar.kernel, self._arrivals.arrays

    def fire_due(self, horizon_s: float) -> int:
        """Make the queued firings due by ``horizon_s`` with the twin's compiled firing path, for
        a rig that has no inner loop (the physics held still); returns how many were made."""
        firing, sonar, store = self.kernel_arguments()
        fired = int(fire_due(horizon_s, firing, self.sonar.views(self.data()), sonar, store))
        self.take_fired()
        return fired

    def take_fired(self) -> None:
        """Take back the firings the compiled loop made (the log's rows, with their host poses):
        each opened its window, read when its round closes."""
        made = self.queue.take_log()
        if made:
            self.fired += len(made)
            self._fired_rows.extend(made)

    def _take_windows(self, round_index: int) -> list[tuple[float, int, int, float, float, float]]:
        """The firings of round ``round_index`` made so far, in the order they were made, no
        longer held; those of other rounds are kept."""
        mine = [row for row in self._fired_rows if row[2] == round_index]
        if mine:
            self._fired_rows = [row for row in self._fired_rows if row[2] != round_index]
        return mine

    def _close_windows(self, round_index: int) -> None:
        """Each range timer of the round, in the order they ran out. They are read together when
        the round closes (after the last has run out): a reading depends only on the echoes
        inside its own window, which are all stored by then, and the readings are taken (and
        their jitter drawn) in the order the timers ran out, so this is the same as reading each
        when its timer ran out, for one event a round instead of one a sensor."""
        windows = self._take_windows(round_index)
        if not windows:
            return
        self._arrivals.forget_before(min(row[0] for row in windows) - self.sonar.params.max_time_s)
        readings = self._round_readings.setdefault(round_index, [])
        found = self.sonar.readings([(row[1], row[0]) for row in windows], self._arrivals, self.params.mode)
        if self.note_poses:
            for reading, row in zip(found, windows):
                reading.host_pose = row[3:]
        readings.extend(found)

    # --------------------------------------------------------------- rejection

    def _close_round(self, t: float, round_index: int, phase: str) -> None:
        self._close_windows(round_index)
        readings = {r.sensor: r for r in self._round_readings.pop(round_index, [])}
        ranges: list[float | None] = [None] * SONAR_COUNT
        valid = [False] * SONAR_COUNT
        vx, vy = self.velocity() if self.params.compensate_velocity else (0.0, 0.0)
        for sensor, reading in readings.items():
            ranges[sensor] = reading.range_m
            previous = self._previous.get(sensor)
            accepted: bool | None = None
            if reading.range_m is not None and previous is not None and previous.range_m is not None:
                axis = self.axis_angle(sensor)
                dt = reading.fire_time_s - previous.fire_time_s
                expected = -(vx * math.cos(axis) + vy * math.sin(axis)) * dt  # closing on an obstacle
                accepted = bool(abs(reading.range_m - previous.range_m - expected) <= self.params.rejection_threshold_m)
                valid[sensor] = bool(accepted)
            self._previous[sensor] = reading
            if self.on_reading is not None:
                self.on_reading(reading, accepted)
        self.rounds_done += 1
        self.on_round(SensingRound(round_index, phase, t, ranges, valid, list(readings.values())))
