"""What the tyres' spin resistance costs where each place puts it (issue 24): ``twin bench``'s
round (twin/bench.py) with the resistance on the steering shafts (the earlier model) and at the
contact patches (the model), alternated round by round in one process, so that the ratios compare
like with like on a noisy machine. ``mj_step`` alone (the bare compiled replay of the twin's own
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

PLACES = ("shafts", "patch")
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
    params = {place: DEFAULT_PARAMS.with_changes(simulation={"spin_resistance": place}) for place in PLACES}
    rounds: dict[str, list[dict]] = {place: [] for place in PLACES}
    with tempfile.TemporaryDirectory(prefix="spin-cost-") as folder:
        for place in PLACES:
            bench_round(0.2, Path(folder), -1, params[place])  # compile or load the kernels
        for k in range(args.rounds):
            for place in PLACES:
                rounds[place].append(bench_round(args.seconds, Path(folder), k, params[place]))
    print("| spin resistance | " + " | ".join(COLUMNS) + " |")
    print("| --- |" + " --- |" * len(COLUMNS))
    for place in PLACES:
        medians = [statistics.median(r[c] for r in rounds[place]) for c in COLUMNS]
        print(f"| {place} | " + " | ".join(f"{m:.3g}" for m in medians) + " |")


if __name__ == "__main__":
    main()
