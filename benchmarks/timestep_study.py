"""The timestep study (issue 12): the Chapter 7 drive figures, the drive-square odometry and one
Chapter 8 run at the model's 1.024 ms step and at the chips' own 2.048 ms, in one run.

The tolerance is stated before the run (TOLERANCE): a figure stays if the coarse step moves it
by no more than 5% of its size, or by no more than the absolute floor of its unit for figures
near zero (1 mm, 0.2 degrees, 0.01 s, 1 count, 0.5 percentage point). The coarser step would be
kept only if every figure stays; the contact and coupling time constants are set in steps
(SimulationParams), so they scale with the step as MuJoCo requires (two steps each).

    python benchmarks/timestep_study.py [--quick] [--set GROUP.FIELD=VALUE]...

``--set`` changes a parameter at both steps (a variant of the robot, as ``twin run --set``), to
ask what the coarse step alone moves on that variant.

Prints the table as Markdown (paste it into the model card with the run's date).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
import time
from pathlib import Path

from experiments.context import ExperimentContext
from experiments.registry import get_experiment
from experiments.spec import SpecError, check_overrides
from twin.runtime import TwinNumericalError

TIMESTEPS_S = (0.001024, 0.002048)
RELATIVE_TOLERANCE = 0.05
EXPERIMENTS = ("step-response", "turn-test", "trapezoidal", "curvature", "drive-square", "resync-translation")
# figure -> (its unit, the absolute floor below which a change is within the tolerance)
FLOORS = {"_m": ("m", 1e-3), "_deg": ("deg", 0.2), "_s": ("s", 0.01), "_counts": ("counts", 1.0),
          "_pct": ("%", 0.5), "_m_s": ("m/s", 0.002)}


def _floor(key: str) -> float:
    for suffix, (_, floor) in sorted(FLOORS.items(), key=lambda kv: -len(kv[0])):
        if key.endswith(suffix):
            return floor
    return 0.0


def _scalars(prefix: str, value, out: dict) -> None:
    """Every number in an experiment's typed result (a dataclass, registry.py), by dotted path."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, bool) or value is None:
        return
    if isinstance(value, (int, float)):
        out[prefix] = float(value)
    elif isinstance(value, dict):
        for k, v in value.items():
            _scalars(f"{prefix}.{k}" if prefix else k, v, out)


def run(name: str, timestep_s: float, quick: bool, sets: tuple[str, ...] = ()) -> tuple[dict, float, str | None]:
    """The experiment's scalar figures and wall time at a timestep (with the parameter changes
    ``sets``, PATH=VALUE), or the numerical failure."""
    params = check_overrides(get_experiment(name), sets).params.with_changes(simulation={"timestep_s": timestep_s})
    with tempfile.TemporaryDirectory() as folder:
        context = ExperimentContext(Path(folder), seed=0, quick=quick, rerun=False, progress=False, params=params)
        start = time.perf_counter()
        try:
            metrics = get_experiment(name).run(context)
        except TwinNumericalError as error:
            return {}, time.perf_counter() - start, str(error)
        finally:
            context.close()
        wall = time.perf_counter() - start
    flat: dict = {}
    _scalars("", metrics, flat)
    return flat, wall, None


def compare_figures(before: dict, after: dict, verdicts: list[bool], only_outside: bool = False) -> list[str]:
    """The table's rows of the figures both runs have, each judged by the study's tolerance
    (RELATIVE_TOLERANCE, or the floor of its unit near zero); each verdict appended to
    ``verdicts``; with ``only_outside`` the rows of those outside it alone."""
    rows = []
    for key in sorted(set(before) & set(after)):
        a, b = before[key], after[key]
        leaf = key.rsplit(".", 1)[-1]
        if leaf.startswith("_") or leaf in ("seed", "sim_time_s") or not (math.isfinite(a) and math.isfinite(b)):
            continue
        within = abs(b - a) <= max(RELATIVE_TOLERANCE * abs(a), _floor(leaf))
        verdicts.append(within)
        if not (within and only_outside):
            rows.append(f"| {key} | {a:.6g} | {b:.6g} | {b - a:+.3g} | {'within' if within else '**outside**'} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="the experiments' quick variants")
    parser.add_argument("--set", action="append", default=[], metavar="GROUP.FIELD=VALUE",
                        help="a parameter changed at both steps (repeatable)")
    args = parser.parse_args()
    sets = tuple(args.set)
    try:
        for name in EXPERIMENTS:
            check_overrides(get_experiment(name), sets)
    except SpecError as error:
        parser.exit(2, f"timestep_study: error: {error}\n")
    if sets:
        print(f"parameters changed at both steps: {', '.join(sets)}\n")
    rows, verdicts = [], []
    for name in EXPERIMENTS:
        (fine, fine_wall, fine_failed), (coarse, coarse_wall, coarse_failed) = (run(name, dt, args.quick, sets)
                                                                                for dt in TIMESTEPS_S)
        rows.append(f"| **{name}** | wall {fine_wall:.1f} s | wall {coarse_wall:.1f} s | | |")
        for failed, step in ((fine_failed, TIMESTEPS_S[0]), (coarse_failed, TIMESTEPS_S[1])):
            if failed:
                verdicts.append(False)
                rows.append(f"| {name} at {step * 1000:.3f} ms | **failed**: {failed} | | | **outside** |")
        rows += compare_figures(fine, coarse, verdicts)
    print("| figure | 1.024 ms | 2.048 ms | change | tolerance |")
    print("| --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    keep = bool(verdicts) and all(verdicts)  # no figure compared is no evidence for the coarse step
    print(f"\n{sum(verdicts)} of {len(verdicts)} figures within the tolerance; "
          f"{'keep 2.048 ms' if keep else 'keep 1.024 ms'}.")


if __name__ == "__main__":
    main()
