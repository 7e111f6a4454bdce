"""``twin bench``'s ratios on a shared machine: the twin's own CPU time, not the wall clock.

``twin bench`` times with the wall clock, which on this 2-core machine shared by several jobs
counts the time the others take (ratios of 0.8 to 3.2 between rounds of one run at a load of
12). This times the same three runs as its rounds (the twin with the sonar, without it, and
bare ``mj_step`` replaying the twin's torques from compiled code; twin/bench.py) by this
process's CPU time, repeated and alternated, and gives the least of each: what the code costs
with the others' time left out (they still share the caches). Prints what it measured:
    python benchmarks/twin_overhead.py [--seconds 2] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import time

from twin.bench import _replay, _scenario


def cpu_s(fn) -> float:
    start = time.process_time()
    fn()
    return time.process_time() - start


def measure(seconds: float) -> dict:
    """One repeat: CPU seconds of the twin with and without the sonar and of the bare replay."""
    loud = _scenario(sonar=True)
    loud_s = cpu_s(lambda: loud.run_for(seconds))
    quiet = _scenario(sonar=False)
    quiet_s = cpu_s(lambda: quiet.run_for(seconds))
    traced = _scenario()
    _, torques, _ = traced.experimenter.trace(seconds)
    data = traced._scene.make_data()
    bare_s = cpu_s(lambda: _replay(traced._model._address, data._address, data.ctrl, torques))
    return {"steps": len(torques), "bursts": loud._eeruf.fired, "sonar": loud_s, "quiet": quiet_s, "bare": bare_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=5, help="repeats; the least of each is kept")
    args = parser.parse_args()
    measure(0.2)  # compile (or load) and warm
    runs = [measure(args.seconds) for _ in range(args.repeats)]
    best = {key: min(r[key] for r in runs) for key in ("sonar", "quiet", "bare")}
    steps, bursts = runs[0]["steps"], runs[0]["bursts"]
    print(f"{args.seconds:g} s simulated ({steps} steps, {bursts} bursts), least CPU time of {args.repeats} repeats; "
          f"load averages {', '.join(f'{v:.1f}' for v in os.getloadavg())}")
    for key, label in (("bare", "bare mj_step (compiled replay)"), ("quiet", "twin without the sonar"),
                       ("sonar", "twin with the sonar")):
        print(f"  {label:<32} {best[key] / steps * 1e6:7.2f} us a step   x{best[key] / best['bare']:.3f}"
              f"   real-time factor {args.seconds / best[key]:5.1f}")
    print(f"  the sonar: {(best['sonar'] - best['quiet']) / max(bursts, 1) * 1e6:.0f} us a burst "
          f"(its compiled bursts and Python's rounds)")


if __name__ == "__main__":
    main()
