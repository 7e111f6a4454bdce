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

from model.checks import finite_number
from model.thesis import SONAR_COUNT
from twin.scheduler import Scheduler
from twin.sensors.sonar import ArrivalStore, SonarArray, SonarReading
from twin.sensors.sonar_kernels import H_SIZE, Q_HEAD, Q_LOGGED, Q_SIZE, Q_TAIL

# sensors.md: T_lag, T_wait,a, T_wait,b (ms) for sensors 1..8, at the 200 ms reference period.
REFERENCE_PERIOD_S = 0.200
LAG_MS = (0, 25, 50, 75, 100, 125, 150, 175)
WAIT_A_MS = (24, 24, 24, 24, 24, 24, 24, 24)
WAIT_B_MS = (18, 12, 6, 0, 20, 14, 8, 2)


def fire_offsets_s(period_s: float, phase: str, lags: bool = True) -> np.ndarray:
    """Firing times within a period for phase "a" or "b", scaled by ``period_s`` (sensors.md).
    ``lags=False`` fires at the wait times only (the crosstalk tests of §7.3b)."""
    wait = WAIT_A_MS if phase == "a" else WAIT_B_MS
    lag = LAG_MS if lags else (0,) * 8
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
    sensors: tuple[int, ...] = tuple(range(8))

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
    """The firings EERUF has scheduled, for the twin's compiled loop to make at their times
    (twin/inner_loop.py, :func:`twin.sensors.sonar_kernels.fire_due`), and the log of those made
    (time, sensor, round, the host's x and y, the sensor's axis), which EERUF takes back."""

    def __init__(self, capacity: int = 64):
        self.queue = np.zeros((capacity, 3))  # time, sensor, round; in time order
        self.log = np.zeros((capacity, 6))
        self.state = np.zeros(Q_SIZE, dtype=np.int64)  # head, tail, rows logged
        self.host = np.zeros(H_SIZE)  # the host's x, y, chassis angle, head angle, written before each run

    @property
    def pending(self) -> int:
        return int(self.state[Q_TAIL] - self.state[Q_HEAD])

    def push(self, times: np.ndarray, sensors: np.ndarray, round_index: int) -> None:
        """Queue firings (in time order, after those queued already)."""
        head, tail = int(self.state[Q_HEAD]), int(self.state[Q_TAIL])
        live = self.queue[head:tail].copy()
        capacity = len(self.queue)
        need = len(live) + len(times)
        if need > capacity:
            capacity = 2 * need
            self.queue, self.log = np.zeros((capacity, 3)), np.zeros((capacity, 6))
        self.queue[:len(live)] = live
        rows = np.column_stack((times, sensors, np.full(len(times), round_index)))
        self.queue[len(live):need] = rows
        self.state[Q_HEAD], self.state[Q_TAIL] = 0, need

    def take_log(self) -> np.ndarray:
        """The firings made since the last call."""
        n = int(self.state[Q_LOGGED])
        if n == 0:
            return self.log[:0]
        rows = self.log[:n].copy()
        self.state[Q_LOGGED] = 0
        return rows


VelocityProvider = Callable[[], tuple[float, float]]  # the host's estimate, world (odometric) frame
AxisProvider = Callable[[int], float]  # a sensor's axis angle in the odometric frame (host's estimate)


class EERUF:
    """Runs sensing on the scheduler; calls ``on_round`` after each completed round."""

    def __init__(self, scheduler: Scheduler, sonar: SonarArray, data_provider, params: EERUFParams,
                 velocity: VelocityProvider, axis_angle: AxisProvider, on_round: Callable[[SensingRound], None],
                 on_reading: Callable[[SonarReading, bool | None], None] | None = None,
                 position: Callable[[], tuple[float, float]] | None = None, queue: FiringQueue | None = None):
        """With a ``queue`` the firings are made by the twin's compiled loop (which calls
        :meth:`take_fired` after it runs); without one, each is a scheduler event here. The two
        make the same bursts with the same compiled code."""
        self.scheduler = scheduler
        self.sonar = sonar
        self.data = data_provider
        self.params = params
        self.velocity = velocity
        self.axis_angle = axis_angle
        self.on_round = on_round
        self.on_reading = on_reading
        self.position = position
        self._poses: dict[tuple[int, float], tuple[float, float, float]] = {}
        self._arrivals = ArrivalStore()
        self._fire_times = np.full((len(sonar.site_ids), 3), -np.inf)  # sensor -> its recent and scheduled firings
        self._sensor_index = np.asarray(params.sensors, dtype=np.int64)
        self._previous: dict[int, SonarReading] = {}
        self._round_readings: dict[int, list[SonarReading]] = {}
        self._open_windows: dict[int, list[tuple[int, float]]] = {}  # round -> (sensor, firing time)
        self.rounds_done = 0
        self.running = False
        self.fired = 0
        self.queue = queue
        self._loop_key: tuple | None = None  # the arrays the cached loop arguments hold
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
        offsets = fire_offsets_s(self.params.period_s, phase, self.params.lags)
        self._round_readings[round_index] = []
        sensors = self._sensor_index
        table = self._fire_times  # the last three firings of each sensor: enough to know who listens
        table[sensors, :-1] = table[sensors, 1:]
        table[sensors, -1] = t + offsets[sensors]
        if self.queue is not None:
            times = t + offsets[sensors]
            order = np.argsort(times, kind="stable")  # ties in the sensors' order, as the scheduler's
            self.queue.push(times[order], sensors[order], round_index)
        else:
            for sensor in self.params.sensors:
                self.scheduler.at(t + offsets[sensor], lambda tf, s=sensor, r=round_index: self._fire(tf, s, r),
                                  f"sonar.fire.{sensor + 1}")
        # The round is complete when the last of its range timers has run out.
        last = t + max(offsets[s] for s in self.params.sensors) + self.sonar.params.max_time_s
        self.scheduler.at(last + 1e-6, lambda te, r=round_index, ph=phase: self._close_round(te, r, ph), "eeruf.round")

    # ------------------------------------------------------------------- firing

    def _listening(self, t: float) -> np.ndarray:
        """The receivers a burst at ``t`` can reach while they listen: those whose range timer
        runs at some time during the burst's echoes (fired or firing within 61 ms of it)."""
        return np.flatnonzero((np.abs(self._fire_times - t) < self.sonar.params.max_time_s).any(axis=1))

    def _fire(self, t: float, sensor: int, round_index: int) -> None:
        pose = None
        if self.position is not None:
            x, y = self.position()
            pose = (x, y, self.axis_angle(sensor))
        self.sonar.burst_into(self._arrivals, self.data(), sensor, t, self._listening(t))
        self._fired(t, sensor, round_index, pose)

    def _fired(self, t: float, sensor: int, round_index: int, pose: tuple[float, float, float] | None) -> None:
        """A firing made (here or by the compiled loop): its host pose kept, its window opened."""
        if pose is not None:
            self._poses[(sensor, t)] = pose
        self.fired += 1
        self._open_windows.setdefault(round_index, []).append((sensor, t))

    def loop_arguments(self) -> tuple:
        """What the compiled loop needs to make the queued firings (twin/inner_loop.py); the
        store is first given room for all of them."""
        queue, sonar, store = self.queue, self.sonar, self._arrivals
        store.reserve(max(1, queue.pending) * self._arrivals_per_burst)
        key = (store.receiver, queue.queue)
        if self._loop_key is None or self._loop_key[0] is not key[0] or self._loop_key[1] is not key[1]:
            self._loop_key = key
            self._loop_args = (queue.queue, queue.state, queue.log, queue.host, self._fire_times,
                               sonar.params.max_time_s, *sonar.fan_loop_arguments(self.data()), store.receiver,
                               store.time_s, store.intensity, store.transmitter, store.path_m, store.size_array)
        return self._loop_args

    def take_fired(self) -> None:
        """Take back the firings the compiled loop made: their host poses, their windows."""
        for row in self.queue.take_log():
            pose = (float(row[3]), float(row[4]), float(row[5])) if self.position is not None else None
            self._fired(float(row[0]), int(row[1]), int(row[2]), pose)

    def _close_windows(self, round_index: int) -> None:
        """Each range timer of the round, in the order they ran out. They are read together when
        the round closes (after the last has run out): a reading depends only on the echoes
        inside its own window, which are all stored by then, and the readings are taken (and
        their jitter drawn) in the order the timers ran out, so this is the same as reading each
        when its timer ran out, for one event a round instead of one a sensor."""
        windows = self._open_windows.pop(round_index, [])
        if windows:
            self._arrivals.forget_before(min(t for _, t in windows) - self.sonar.params.max_time_s)
        for sensor, t_init in windows:
            self._close_window(sensor, t_init, round_index)

    def _close_window(self, sensor: int, t_init: float, round_index: int) -> None:
        reading = self.sonar.reading_from(self._arrivals, sensor, t_init, self.params.mode)
        reading.host_pose = self._poses.pop((sensor, t_init), None)
        self._round_readings.setdefault(round_index, []).append(reading)

    # --------------------------------------------------------------- rejection

    def _close_round(self, t: float, round_index: int, phase: str) -> None:
        self._close_windows(round_index)
        readings = {r.sensor: r for r in self._round_readings.pop(round_index, [])}
        ranges: list[float | None] = [None] * 8
        valid = [False] * 8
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
