"""`twin reproduce --full`: Chapter 8's figures as distributions (issue 15, point 4).

Each Chapter 8 experiment is swept (experiments/sweep.py) over FULL_SEEDS seeds at the committed
parameters, and over a Latin hypercube of the CHOSEN parameters that drive odometric drift
within their plausible ranges (PARAMETER_RANGES). The report shows each headline figure's
median, interquartile range and extremes over the seeds beside the default run (seed 0), and,
from the hypercube, which parameter moves which figure most (Spearman's rank correlation).
Nothing is fitted here: the parameters are the calibrated ones, the ranges are stated beliefs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from experiments.engine import LocalEngine
from experiments.registry import SUITE
from experiments.sweep import SweepPlan, check_plan, numeric_metrics, range_position, run_sweep

FULL_SEEDS = 16  # issue 15: at least 16 seeds
HYPERCUBE_SAMPLES = 12  # CHOSEN: points of the parameter hypercube (each at seed 0)
# CHOSEN plausible ranges of the unknowns that drive odometric drift (the spec gives none):
PARAMETER_RANGES = {
    "steering.belt_axial_stiffness_n": (5000.0, 20000.0),  # the steering belts: half to twice the chosen 10 kN
    "drive.transmission_stiffness_nm_per_rad": (10.0, 40.0),  # the drive belts and gears: half to twice 20 N m/rad
    "simulation.wheel_contact_solref_timeconst_steps": (2.0, 4.0),  # contact softness: as stiff as MuJoCo allows to twice as soft
    # the belts' misalignment, from aligned to the thesis's measured 0.24 and 0.48 degrees (§7.2d)
    "steering.misalignment_deg": ((0.0, 0.0, 0.0), (0.0, 0.24, 0.48)),
    # the tyres' sliding friction: from below the smooth floor's 0.35 to above the carpet's 0.8 (the floor)
    "tyre_friction": (0.3, 0.9),
}
NOT_DISTRIBUTED = ("drift-budget-triangle", "drift-budget-square")  # a budget by cause, not a figure of chance
HEADLINE_PREFIXES = ("nodes", "links", "coverage", "collisions", "mapping_collisions", "complete",
                     "without_correction.", "with_correction.", "final_true_error", "visits_to_settle",
                     "components_after", "links_added", "illegal_links_added")


def _headline(metric: str) -> bool:
    return metric.startswith(HEADLINE_PREFIXES)


def run_distributions(out_dir: Path, jobs: int | None, progress: bool = True, seeds: int = FULL_SEEDS,
                      samples: int = HYPERCUBE_SAMPLES, names: list[str] | None = None,
                      quick: bool = False) -> dict[str, tuple[SweepPlan, list, SweepPlan, list]]:
    """The two sweeps of every Chapter 8 experiment (or of ``names``), into
    ``out_dir/distributions/<name>/``; resumable as every sweep is."""
    out: dict = {}
    engine = LocalEngine(jobs)
    for name in names or [n for n in SUITE.names(8) if n not in NOT_DISTRIBUTED]:
        base = out_dir / "distributions" / name
        over_seeds = check_plan(name, list(range(seeds)), quick=quick)
        seeded = run_sweep(over_seeds, base / "seeds", engine, progress=progress)
        cube = check_plan(name, [0], ranges=PARAMETER_RANGES, samples=samples, quick=quick)
        sampled = run_sweep(cube, base / "parameters", engine, progress=progress)
        out[name] = (over_seeds, seeded.rows, cube, sampled.rows)
    return out


def distributions_section(results, sweeps: dict) -> list[str]:
    """The report's section: per experiment, the headline figures over the seeds beside the
    default run, and the parameter that moves each most."""
    lines = ["## Chapter 8 as distributions (`twin reproduce --full`)", "",
             f"Each Chapter 8 experiment over {FULL_SEEDS} seeds at the calibrated parameters, and over "
             f"{HYPERCUBE_SAMPLES} points of a Latin hypercube of the unknowns that drive odometric drift: "
             + ", ".join(f"`{p}` {_fmt(lo)} to {_fmt(hi)}" for p, (lo, hi) in PARAMETER_RANGES.items())
             + ". Spearman's rank correlation over the hypercube says which moves a figure most "
             "(|rho| near 1: strongly; with this few points, below about 0.6 is noise; a tuple range is ranked "
             "by its largest element). The floor's spin and rolling resistance stay the tile's.", ""]
    for name, (seed_plan, seed_rows, cube_plan, cube_rows) in sweeps.items():
        metrics = [m for m in numeric_metrics(seed_rows, seed_plan) if _headline(m)]
        default = {k: v for k, v in next((r for r in seed_rows if r["seed"] == 0), {}).items()}
        complete = [r for r in seed_rows if r["status"] == "complete"]
        lines += [f"### {SUITE[name].title}", "",
                  f"{len(complete)} of {len(seed_rows)} seeded runs complete; folder `distributions/{name}/`.", "",
                  "| figure | seed 0 | median | interquartile range | min | max | moved most by (rho) |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        cube_complete = [r for r in cube_rows if r["status"] == "complete"]
        for metric in metrics:
            values = np.array([r[metric] for r in complete], dtype=float)
            q25, median, q75 = np.percentile(values, [25, 50, 75])
            seed0 = default.get(metric)
            seed0 = f"{seed0:.4g}" if isinstance(seed0, (int, float)) else "-"
            lines.append(f"| {metric} | {seed0} | {median:.4g} | {q25:.4g} to {q75:.4g} | "
                         f"{values.min():.4g} | {values.max():.4g} | {_most(metric, cube_complete)} |")
        lines += ["", f"![{name} over seeds](distributions/{name}/seeds/summary.png)", ""]
    return lines


def _fmt(bound) -> str:
    return "(" + ", ".join(f"{v:g}" for v in bound) + ")" if isinstance(bound, tuple) else f"{bound:g}"


def _most(metric: str, rows: list[dict]) -> str:
    """The parameter with the largest |Spearman rho| against ``metric`` over the hypercube."""
    if len(rows) < 4:
        return "-"
    y = np.array([r.get(metric, np.nan) for r in rows], dtype=float)
    if not np.all(np.isfinite(y)) or np.ptp(y) == 0:
        return "none (constant)"
    best = ("-", 0.0)
    for path in PARAMETER_RANGES:
        rho = spearmanr([range_position(r[path]) for r in rows], y).statistic
        if np.isfinite(rho) and abs(rho) > abs(best[1]):
            best = (path, float(rho))
    return f"`{best[0]}` ({best[1]:+.2f})"
