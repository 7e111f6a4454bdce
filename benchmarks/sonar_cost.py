"""Where the sonar's time goes in the twin (issue 26): ``twin bench``'s scene (the rectangle, a
trapezoidal move, EERUF at 200 ms) run with and without the sonar, split into

* the compiled loop (``inner_loop.advance``: the physics, the motors and the sonar's bursts made
  in it, and numba's call into it) and the Python between its calls (EERUF's period starts and
  round closes: the readings, rejection, the host's round), timed in place during the run by
  this process's CPU time (the others' load left out);
* one burst's compiled parts, repeated from compiled code on the run's last state (so no call
  overhead is counted): the fan's cast against the arena, the first echoes, the second
  reflection's casts and echoes, and the range timers' detection over the arrival store;
* the per-call cost of numba's entry into the loop and of a round's readings from Python.

Each figure is the minimum over repeats (this 2-core machine is shared: the minimum is what the
code costs, the load only adds to it); the run's own split is a median over rounds, alternating
the sonar on and off (CPU time has a resolution of a few milliseconds here: runs of seconds).
Prints what it measured:
    python benchmarks/sonar_cost.py [--seconds 5] [--rounds 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from controllers.compiled import njit
from twin import inner_loop
from twin.bench import _scenario
from twin.sensors.sonar_kernels import (burst_into_store, cast_fan, detect_at, first_echoes, gather_hits,
                                        listening, second_echoes)


@njit(cache=True)
def _repeat_burst(n, mj, sonar, sensor, receivers, t, store) -> int:
    size = store.size[0]
    total = 0
    for _ in range(n):
        store.size[0] = size
        total += burst_into_store(mj, sonar, sensor, receivers, t, store)
    store.size[0] = size
    return total


@njit(cache=True)
def _repeat_cast(n, mj, sonar, site) -> int:
    hits = 0
    for _ in range(n):
        cast_fan(mj, sonar, site)
        hits = gather_hits(sonar)
    return hits


@njit(cache=True)
def _repeat_echoes(n, sonar, hits, receivers, t, store, second) -> int:
    start = store.size[0]
    count = 0
    for _ in range(n):
        count = second_echoes(sonar, hits, receivers, t, store, start) if second else \
            first_echoes(sonar, hits, receivers, t, store, start)
    return count


@njit(cache=True)
def _repeat_detect(n, store, sensor, init_time, detector) -> float:
    t = 0.0
    for _ in range(n):
        t, _ = detect_at(store, sensor, init_time, detector)
    return t


def best_us(fn, repeats: int = 15) -> float:
    """The least wall time of ``fn()`` over ``repeats`` calls (us)."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best * 1e6


def run_split(seconds: float, sonar: bool) -> dict:
    """One run of the bench's scene, its CPU time split into the compiled loop and Python."""
    real = inner_loop.advance
    spent = {"advance": 0.0, "calls": 0}

    def timed(*args):
        start = time.process_time()
        reason = real(*args)
        spent["advance"] += time.process_time() - start
        spent["calls"] += 1
        return reason

    twin = _scenario(sonar=sonar)
    inner_loop.advance = timed
    try:
        start = time.process_time()
        twin.run_for(seconds)
        wall = time.process_time() - start
    finally:
        inner_loop.advance = real
    return {"wall": wall, "advance": spent["advance"], "calls": spent["calls"], "bursts": twin._eeruf.fired,
            "rounds": twin._eeruf.rounds_done, "twin": twin}


def burst_parts(twin, repeats: int = 200) -> dict:
    """One burst's compiled parts on ``twin``'s state, each per call (us, least over repeats)."""
    eeruf = twin._eeruf
    firing, sonar, store = eeruf.kernel_arguments()
    views = twin._sonar.views(twin._data)
    receivers = np.arange(len(twin._sonar.site_ids), dtype=np.int64)
    sensor, t = 0, twin.time_s
    store_arrays = eeruf._arrivals.arrays
    eeruf._arrivals.reserve(eeruf._arrivals_per_burst)
    store_arrays = eeruf._arrivals.arrays
    site = int(twin._sonar.site_ids[sensor])
    hits = _repeat_cast(1, views, sonar, site)
    first = _repeat_echoes(1, sonar, hits, receivers, t, store_arrays, False)
    second = _repeat_echoes(1, sonar, hits, receivers, t, store_arrays, True)
    _repeat_burst(1, views, sonar, sensor, receivers, t, store_arrays)
    listening(firing.fire_times, t, twin._sonar.params.max_time_s)
    detector = twin._sonar.detectors[eeruf.params.mode]
    window = t - 0.5 * twin._sonar.params.max_time_s
    _repeat_detect(1, store_arrays, sensor, window, detector)
    per = {
        "burst (8 receivers)": best_us(lambda: _repeat_burst(repeats, views, sonar, sensor, receivers, t,
                                                              store_arrays)) / repeats,
        "fan cast + gather": best_us(lambda: _repeat_cast(repeats, views, sonar, site)) / repeats,
        "first echoes": best_us(lambda: _repeat_echoes(repeats, sonar, hits, receivers, t, store_arrays,
                                                       False)) / repeats,
        "second reflection": best_us(lambda: _repeat_echoes(repeats, sonar, hits, receivers, t, store_arrays,
                                                            True)) / repeats,
        "detection (one range timer)": best_us(lambda: _repeat_detect(repeats, store_arrays, sensor, window,
                                                                      detector)) / repeats,
    }
    per["_counts"] = (hits, first, second, eeruf._arrivals.size)
    return per


def python_parts(twin) -> dict:
    """Per-call costs of what Python does around the loop (us, least over repeats)."""
    r = twin._loop
    r["stop_step"] = r["step"]
    firing, sonar, store = twin._eeruf.kernel_arguments()
    args = (twin._views, twin._loop_array, twin._drives, twin._sensors, twin._patches, firing, sonar, store,
            twin._no_trace)
    n = 50
    t_read = twin.time_s - 0.5 * twin._sonar.params.max_time_s
    state = twin._sonar.rng.bit_generator.state
    costs = {
        "numba's entry into the loop": best_us(lambda: [inner_loop.advance(*args) for _ in range(n)]) / n,
        "one range timer read from Python (SonarArray.reading)": best_us(lambda: [twin._sonar.reading(
            3, t_read, twin._eeruf._arrivals) for _ in range(n)]) / n,
    }
    twin._sonar.rng.bit_generator.state = state
    return costs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run")
    parser.add_argument("--rounds", type=int, default=3, help="runs with and without the sonar, alternated")
    args = parser.parse_args()
    run_split(1.0, True)  # compile (or load) and warm: long enough for rounds to close
    run_split(1.0, False)
    runs = {True: [], False: []}
    for _ in range(args.rounds):
        for sonar in (True, False):
            runs[sonar].append(run_split(args.seconds, sonar))
    quiet_wall = statistics.median(r["wall"] for r in runs[False])
    loud = runs[True]
    median = {key: statistics.median(r[key] for r in loud) for key in ("wall", "advance")}
    bursts, rounds, calls = loud[0]["bursts"], loud[0]["rounds"], loud[0]["calls"]
    print(f"{args.seconds:g} s simulated, {bursts} bursts, {rounds} rounds, {calls} calls into the loop; "
          f"medians of {args.rounds} runs each way")
    print(f"  twin without the sonar        {quiet_wall * 1e3:8.1f} ms")
    print(f"  twin with the sonar           {median['wall'] * 1e3:8.1f} ms  (x{median['wall'] / quiet_wall:.3f})")
    print(f"    in the compiled loop        {median['advance'] * 1e3:8.1f} ms  "
          f"(+{(median['advance'] - quiet_wall) * 1e3:.1f} ms over the quiet twin: bursts and entries)")
    print(f"    in Python between its calls {(median['wall'] - median['advance']) * 1e3:8.1f} ms  "
          f"({(median['wall'] - median['advance']) / max(rounds, 1) * 1e6:.0f} us a round)")
    twin = loud[-1]["twin"]
    parts = burst_parts(twin)
    hits, first, second, stored = parts.pop("_counts")
    print(f"one burst's compiled parts (least of repeats; {hits} of {len(twin._sonar.rays.theta)} rays hit, "
          f"{first} first and {second} second arrivals, {stored} stored):")
    for name, us in parts.items():
        print(f"  {name:<36} {us:8.1f} us")
    print("Python's per-call costs (least of repeats):")
    for name, us in python_parts(twin).items():
        print(f"  {name:<56} {us:8.1f} us")


if __name__ == "__main__":
    main()
