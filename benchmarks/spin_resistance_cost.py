"""What the tyres' spin resistance costs where each place puts it (issue 24): ``twin bench``'s
round (twin/bench.py) with the earlier model (the resistance on the steering shafts, MuJoCo's
default frictional impedance), the resistance on the shafts at the model's impedance, and the
model (the contact patches, the friction stiff against creep), alternated round by round in one
process, so that the ratios compare like with like on a noisy machine. ``mj_step`` alone (the bare compiled replay of the twin's own
torques on the same model) and the whole twin without the sonar, per step, with the overhead
ratio of each.

    python benchmarks/spin_resistance_cost.py [--seconds 5] [--rounds 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from model.params import DEFAULT_PARAMS
from twin.bench import bench_round, check_arguments

VARIANTS = {  # name -> SimulationParams changes
    "earlier model: shafts, impratio 1": {"spin_resistance": "shafts", "contact_impratio": 1.0},
    "shafts, impratio 100": {"spin_resistance": "shafts"},
    "the model: patches, impratio 100": {},
}
COLUMNS = ("mj_step_us", "twin_step_no_sonar_us", "overhead_ratio_no_sonar", "twin_step_us", "overhead_ratio")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    try:
        check_arguments(args.seconds, args.rounds)
    except ValueError as error:
        parser.error(str(error))
    params = {name: DEFAULT_PARAMS.with_changes(simulation=changes) for name, changes in VARIANTS.items()}
    rounds: dict[str, list[dict]] = {name: [] for name in VARIANTS}
    with tempfile.TemporaryDirectory(prefix="spin-cost-") as folder:
        for name in VARIANTS:
            bench_round(0.2, Path(folder), -1, params[name])  # compile or load the kernels
        for k in range(args.rounds):
            for name in VARIANTS:
                rounds[name].append(bench_round(args.seconds, Path(folder), k, params[name]))
    print("| variant | " + " | ".join(COLUMNS) + " |")
    print("| --- |" + " --- |" * len(COLUMNS))
    for name in VARIANTS:
        medians = [statistics.median(r[c] for r in rounds[name]) for c in COLUMNS]
        print(f"| {name} | " + " | ".join(f"{m:.3g}" for m in medians) + " |")


if __name__ == "__main__":
    main()
