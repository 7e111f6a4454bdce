"""The sonar kernels' short cuts (issue 26) give the answers of the full arithmetic: the mirror
test without its arc cosine where the angle is plainly too wide, a point rejected as behind a
receiver before its distance only where the receiver's cosine says it cannot hear it, the
directivity's grid points worked out as they are stored, and the second reflection's
arrivals skipped before their directivity only where they fall under its floor; and a round's
range timers read in one compiled call give the readings read one at a time; and a range timer
detects over the arrivals of its own window what it detects over everything stored, and
passing over the windows under their bound what the plain search finds; and a round's firings
are queued and noted in each sensor's firing times."""

import dataclasses
import math

import numpy as np
import pytest

from model.scene import load_scene
from twin.sensors.sonar import ArrivalStore, SonarArray, SonarParams
from twin.sensors.eeruf import FiringQueue
from twin.sensors.sonar_kernels import (_interp, _mirror_reaches, _plainly_behind, _toward, detect_at, detect_kernel,
                                        envelope, receiver_level)


def test_the_mirror_test_agrees_with_the_arc_cosine_at_every_angle():
    rng = np.random.default_rng(7)
    radius, accept_min = 0.0192, math.radians(1.5)
    cases = 0
    for r_rx in (0.005, 0.02, 0.3, 1.0, 4.0):
        accept = max(radius / r_rx, accept_min)
        # angles spread round the acceptance, and some within a few units of rounding of it
        angles = np.concatenate([rng.uniform(0.0, math.pi, 400), accept + rng.uniform(-1e-12, 1e-12, 50),
                                 accept * (1 + np.linspace(-1e-6, 1e-6, 50))])
        for angle in angles:
            u = np.array([1.0, 0.0, 0.0])
            f = np.array([math.cos(angle), math.sin(angle), 0.0])
            c = min(1.0, float(u @ f))
            expected = math.acos(c) < accept
            assert _mirror_reaches(*u, *f, r_rx, radius, accept_min) == expected, (r_rx, angle)
            cases += expected
    assert cases > 100  # both answers were asked for


def test_a_point_is_plainly_behind_a_receiver_only_where_its_cosine_says_so():
    rng = np.random.default_rng(5)
    axes = rng.normal(size=(8, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    rx_pos = rng.uniform(-1.0, 1.0, size=(8, 3))
    behind = heard = 0
    for _ in range(400):
        j = int(rng.integers(8))
        # points round the receiver, many of them within rounding of its face's plane
        side = rng.normal(size=3)
        side -= (side @ axes[j]) * axes[j]
        offset = rng.choice([0.0, 1e-17, -1e-17, 1e-13, -1e-13, 1e-6, -1e-6, 0.3, -0.3])
        point = rx_pos[j] + rng.uniform(0.01, 5.0) * side - offset * axes[j] if rng.random() < 0.7 else \
            rx_pos[j] + rng.normal(size=3)
        c_rx = _toward(*point, j, rx_pos, axes)[4]
        rejected = _plainly_behind(*point, j, rx_pos, axes)
        assert not (rejected and c_rx > 0.0), (point, c_rx)
        if c_rx < -1e-9:
            assert rejected, (point, c_rx)  # it rejects what is plainly behind
        behind += rejected
        heard += c_rx > 0.0
    assert behind > 50 and heard > 50


@pytest.mark.parametrize("arena", ["rectangle", "rectangle-circle"])
def test_the_second_reflection_drops_only_what_falls_under_its_floor(arena):
    scene = load_scene(arena, "tile")
    data = scene.make_data()
    sonar = SonarArray(scene.model)
    floor = float(sonar.record["second_bounce_floor_intensity"])
    unfloored = SonarArray(scene.model)
    unfloored.record["second_bounce_floor_intensity"] = 0.0  # every arrival worked out in full, none dropped
    first_only = SonarArray(scene.model, dataclasses.replace(SonarParams(), second_bounce_rays=0))
    dropped = kept = 0
    for transmitter in range(len(sonar.site_ids)):
        got = sonar.burst(data, transmitter, 0.0)
        full = unfloored.burst(data, transmitter, 0.0)
        first = len(first_only.burst(data, transmitter, 0.0))
        keep = (np.arange(len(full)) < first) | (full.intensity >= floor)
        expected = full.select(keep)
        for name in ("receiver", "time_s", "intensity", "transmitter", "path_m"):
            assert np.array_equal(getattr(got, name), getattr(expected, name)), (transmitter, name)
        dropped += int((~keep).sum())
        kept += len(got) - first
    assert dropped > 0 and kept > 0  # the floor mattered, and second arrivals were heard


def test_a_rounds_readings_in_one_call_are_the_readings_one_at_a_time():
    scene = load_scene("rectangle-circle", "tile")
    data = scene.make_data()
    batched, single = SonarArray(scene.model, seed=11), SonarArray(scene.model, seed=11)
    store = ArrivalStore()
    for k in range(len(batched.site_ids)):
        batched.burst_into(store, data, k, 0.025 * k)
    # each sensor's own window, one long after every echo (nothing heard), and a sensor read twice
    windows = [(k, 0.025 * k) for k in range(len(batched.site_ids))] + [(2, 5.0), (5, 0.125)]
    for mode in ("long", "short"):
        got = batched.readings(windows, store, mode)
        expected = [single.reading(sensor, t, store, mode) for sensor, t in windows]
        assert got == expected
        assert any(r.range_m is None for r in got) and sum(r.range_m is not None for r in got) >= 2
    with pytest.raises(ValueError, match="sonar mode"):
        batched.readings(windows, store, "medium")


def test_detection_over_the_window_alone_is_detection_over_everything_stored():
    scene = load_scene("rectangle-circle", "tile")
    data = scene.make_data()
    sonar = SonarArray(scene.model)
    store = ArrivalStore()
    for k in range(len(sonar.site_ids)):
        sonar.burst_into(store, data, k, 0.025 * k)
    a = store.arrays
    n = store.size
    detected = 0
    for mode, detector in sonar.detectors.items():
        for sensor in range(len(sonar.site_ids)):
            mine = a.receiver[:n] == sensor
            order = np.argsort(a.time_s[:n][mine], kind="mergesort")
            times, power = a.time_s[:n][mine][order], a.intensity[:n][mine][order]
            sources = a.transmitter[:n][mine][order]
            # INIT times from well before the echoes to after them, so windows cut through them
            for init in np.arange(-0.06, 0.24, 0.0017):
                t, index = detect_kernel(times, power, init, detector)
                expected = (t, int(sources[index])) if index >= 0 else (-1.0, -1)
                assert detect_at(a, sensor, init, detector) == expected, (mode, sensor, init)
                detected += index >= 0
    assert detected > 100


def test_the_directivity_reads_its_grid_points_as_index_times_step():
    """The kernels' interpolation works out the table's points instead of reading them: the
    same numbers, bit for bit, as interpolating between the stored points."""
    sonar = SonarArray(load_scene("rectangle").model)
    grid, values = sonar.tables.directivity_theta, sonar.tables.directivity_intensity
    step = grid[1] - grid[0]
    rng = np.random.default_rng(2)
    angles = np.concatenate([rng.uniform(0.0, math.pi / 2, 3000), grid[:50], grid[-3:] - 1e-15, [0.0, math.pi / 2]])
    for theta in angles:
        if theta <= grid[0]:
            expected = values[0]
        elif theta >= grid[-1]:
            expected = 0.0
        else:
            i = int((theta - grid[0]) / step)
            f = (theta - grid[i]) / step
            expected = values[i] * (1.0 - f) + values[i + 1] * f
        assert _interp(theta, grid, values) == expected, theta


def test_a_round_is_queued_after_what_is_queued_and_noted_in_each_sensors_firing_times():
    queue = FiringQueue(sensors=8, capacity=4)
    queue.queue_round(0.0, np.array([0.03, 0.01, 0.02]), np.array([5, 1, 2]), np.array([1, 2, 0]), 0)
    queue.record["head"] = 1  # the first firing made: two still queued
    queue.queue_round(0.2, np.array([0.03, 0.01, 0.02]), np.array([5, 1, 2]), np.array([1, 2, 0]), 1)
    live = queue.arrays.queue[queue.record["head"]:queue.record["tail"]]
    assert len(queue.arrays.queue) >= 5  # it grew
    assert live["sensor"].tolist() == [2, 5, 1, 2, 5] and live["round"].tolist() == [0, 0, 1, 1, 1]
    assert np.array_equal(live["time_s"], [0.02, 0.03, 0.2 + 0.01, 0.2 + 0.02, 0.2 + 0.03])
    table = queue.fire_times
    assert np.array_equal(table[5], [-np.inf, 0.03, 0.2 + 0.03]) and np.array_equal(table[1], [-np.inf, 0.01, 0.2 + 0.01])
    assert np.all(table[[0, 3, 4, 6, 7]] == -np.inf)
    queue.record["head"] = 3  # three more made; the queue has room: the two left move to its front
    queue.queue_round(0.4, np.array([0.03, 0.01, 0.02]), np.array([5, 1, 2]), np.array([1, 2, 0]), 2)
    live = queue.arrays.queue[queue.record["head"]:queue.record["tail"]]
    assert queue.record["head"] == 0 and live["round"].tolist() == [1, 1, 2, 2, 2]
    assert live["sensor"].tolist() == [2, 5, 1, 2, 5] and live["time_s"][1] == 0.2 + 0.03


def _plain_detection(times, intensity, init_time, detector):
    """detect_kernel's search as the spec words it, every tick of every window summed (the
    kernels' own envelope and gain): what the kernel's passing over of windows under their
    bound must leave as it is."""
    n = len(times)
    dt, threshold = detector["tick_s"], detector["threshold"]
    span = (detector["pulses"] + 4.0 * detector["q_cycles"]) / detector["frequency_hz"]
    start, end = init_time + detector["listen_from_s"], init_time + detector["max_time_s"]
    k = 0
    while k < n and times[k] < start - span:
        k += 1
    while k < n:
        t = times[k] if times[k] > start else start
        if t > end:
            break
        stop = min(t + span, end)
        previous_t, previous_level = -1.0, 0.0
        while t < stop:
            lo = k
            while lo > 0 and times[lo - 1] > t - span:
                lo -= 1
            env2 = 0.0
            for i in range(lo, n):
                if times[i] > t:
                    break
                e = envelope(t - times[i], detector)
                env2 += intensity[i] * e * e
            level = receiver_level(env2, t - init_time, detector)
            if level >= threshold:
                crossing = t
                if previous_t >= 0.0 and level > previous_level:
                    crossing = previous_t + dt * (threshold - previous_level) / (level - previous_level)
                heard = [i for i in range(lo, n) if times[i] <= crossing] or [lo]
                return crossing, max(heard, key=lambda i: (intensity[i], -i))
            previous_t, previous_level = t, level
            t += dt
        while k < n and times[k] <= stop:
            k += 1
    return -1.0, -1


def test_detection_passing_over_windows_under_their_bound_is_the_plain_search():
    """Echoes through the gain's ramp scaled from too weak to cross to strong enough, and
    closely round the scale at which they first cross: alone, and as two echoes in one window
    followed by one in the next, which hears the tail of the one before it. The kernel finds
    what the plain search finds."""
    sonar = SonarArray(load_scene("rectangle").model)
    crossed = missed = 0
    for mode, detector in sonar.detectors.items():
        span = (detector["pulses"] + 4.0 * detector["q_cycles"]) / detector["frequency_hz"]
        for at in np.linspace(0.003, 0.045, 8):
            alone = (detector["threshold"] / float(sonar.gain(np.array([at]))[0])) ** 2
            for times, shares in ((np.array([at]), np.array([1.0])),
                                  (at + span * np.array([-0.5, 0.0, 1.01]), np.array([0.1, 0.5, 0.5]))):
                low, high = 0.5, 4.0  # the scale at which the plain search first crosses, by bisection
                for _ in range(60):
                    middle = 0.5 * (low + high)
                    low, high = (low, middle) if _plain_detection(times, alone * middle * shares, 0.0,
                                                                  detector)[1] >= 0 else (middle, high)
                for scale in np.concatenate([np.linspace(0.5, 4.0, 8), high * (1 + np.array(
                        [-1e-3, -1e-5, -1e-8, -1e-12, 0.0, 1e-12, 1e-8, 1e-5, 1e-3]))]):
                    power = alone * scale * shares
                    want = _plain_detection(times, power, 0.0, detector)
                    assert detect_kernel(times, power, 0.0, detector) == want, (mode, at, scale)
                    crossed += want[1] >= 0
                    missed += want[1] < 0
    assert crossed > 100 and missed > 50
