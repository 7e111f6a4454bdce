"""Compile the twin's numba kernels once, so that the first run after set-up starts at once.

``scripts/setup_env.sh`` runs ``python -m twin.warmup --if-cold``: where the cache already
holds this code's compiled kernels (controllers/compiled.py) it does nothing; otherwise it runs
a short drive in the rectangle with the sonar firing, which calls every kernel of the inner loop
(chips, motors, steppers, encoders, bumpers, the sonar's two reflections, EERUF's queue), and
says how long the compilation took.
"""

from __future__ import annotations

import argparse
import sys
import time

import controllers.compiled as compiled
from twin.runtime import Twin, TwinConfig
from twin.sensors.eeruf import EERUFParams

WARMUP_S = 0.6  # CHOSEN: simulated time for three sonar rounds at 200 ms, the head stepped, the drive moving


def compile_kernels() -> float:
    """Run the short drive that compiles (or loads) every kernel; returns its wall time (s)."""
    start = time.perf_counter()
    twin = Twin(TwinConfig(arena="rectangle", floor="tile", seed=0, eeruf=EERUFParams(period_s=0.2)))
    twin.hardware.sensing.start(None)
    twin._drive.set_integral_velocity(2, acceleration_reg=4)
    twin.step_head(4)
    twin.hardware.read_magnetometer(lambda a, b: None)
    twin.run_for(WARMUP_S)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m twin.warmup", description=__doc__.splitlines()[0])
    parser.add_argument("--if-cold", action="store_true", help="do nothing where the kernels are already compiled")
    args = parser.parse_args(argv)
    if args.if_cold and not compiled.CACHE_WAS_COLD:
        return 0
    seconds = compile_kernels()
    print(f"compiled the twin's kernels in {seconds:.0f} s (cached for later runs)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
