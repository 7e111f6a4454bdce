"""The engines' speed, measured in one run (experiments/engine.py):

* 8 quick runs of an experiment with 2 jobs against 1 on the local process pool: the speed-up;
* each engine's cost per run on a task that does nothing: the process pool's against Ray's
  (a local Ray instance), so that a user can judge when runs are long enough for either.

    python benchmarks/sweep_engines.py [--experiment behaviour-mapping-rect] [--runs 8] [--no-ray]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from functools import partial
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from experiments.engine import LocalEngine, RayEngine  # noqa: E402
from experiments.sweep import check_plan, run_spec  # noqa: E402

EMPTY_TASKS = 64  # CHOSEN: enough that the per-task cost dominates the start-up of the workers


def nothing(k: int) -> int:
    return k


def sweep_seconds(experiment: str, runs: int, jobs: int) -> float:
    """The runs' wall time on the engine (the workers' start included; the tables and plots,
    written afterwards in the parent, left out)."""
    plan = check_plan(experiment, list(range(runs)), quick=True)
    with tempfile.TemporaryDirectory() as tmp:
        tasks = {spec.key: partial(run_spec, spec, Path(tmp) / spec.key) for spec in plan.specs}
        start = time.perf_counter()
        list(LocalEngine(jobs).run(tasks))
        return time.perf_counter() - start


def per_task_ms(engine, tasks: int = EMPTY_TASKS) -> tuple[float, float]:
    """(the seconds of an engine.run of one empty task: the workers' start for the pool, a round
    trip for Ray; the marginal cost of each further task, ms)."""
    start = time.perf_counter()
    list(engine.run({"one": partial(nothing, -1)}))
    one = time.perf_counter() - start
    start = time.perf_counter()
    list(engine.run({str(k): partial(nothing, k) for k in range(tasks + 1)}))
    many = time.perf_counter() - start
    return one, (many - one) / tasks * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="behaviour-mapping-rect")
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--no-ray", action="store_true")
    args = parser.parse_args()
    sweep_seconds(args.experiment, 2, 2)  # compile and cache the numba functions first
    one = sweep_seconds(args.experiment, args.runs, 1)
    two = sweep_seconds(args.experiment, args.runs, 2)
    print(f"{args.runs} quick runs of {args.experiment}: {one:.1f} s with 1 job, {two:.1f} s with 2: "
          f"speed-up {one / two:.2f} on {os.cpu_count()} cores")
    warm, local = per_task_ms(LocalEngine(2))
    print(f"local process pool: {local:.2f} ms a task beyond the first; {warm:.2f} s for one task "
          "(the pool of 2 starts at each engine.run)")
    if not args.no_ray:
        start = time.perf_counter()
        engine = RayEngine(2)
        started = time.perf_counter() - start
        try:
            warm, ray = per_task_ms(engine)
        finally:
            engine.close()
        print(f"Ray (local instance): {ray:.2f} ms a task beyond the first; {warm:.3f} s for one task; the "
              f"instance starts in {started:.1f} s, once. Ray's cost a task over the pool's: {ray / local:.2f}")


if __name__ == "__main__":
    main()
