"""`twin reproduce --full`: Chapter 8's figures as distributions (issue 15, point 4; issue 25, item 4).

Each Chapter 8 experiment is swept (experiments/sweep.py) over FULL_SEEDS seeds at the committed
parameters, and over a Latin hypercube of the parameters that drive odometric drift within
their plausible ranges (PARAMETER_RANGES). The report shows each headline figure's median,
interquartile range and extremes over the seeds beside the default run (seed 0), the first
collision's visit as a distribution, the navigation runs' per-visit errors as bands over the
seeds (reports/visit_bands.py), and, from the hypercube, which parameter moves which figure
most (Spearman's rank correlation, with its p-value). Nothing is fitted here: the parameters are
the calibrated ones, the ranges are stated beliefs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from experiments.engine import LocalEngine
from experiments.figures import markdown_table
from experiments.registry import SUITE
from experiments.output import MARKER
from experiments.sweep import SweepPlan, check_plan, numeric_metrics, range_position, run_sweep
from reports.visit_bands import plot_visit_bands, visit_bands

FULL_SEEDS = 32  # issue 25: 32 seeds
HYPERCUBE_SAMPLES = 32  # issue 25: at least 32 points of the parameter hypercube (each at seed 0)
# CHOSEN plausible ranges of the unknowns that drive odometric drift (the spec gives none):
PARAMETER_RANGES = {
    "steering.belt_axial_stiffness_n": (5000.0, 20000.0),  # the steering belts: half to twice the chosen 10 kN
    "drive.transmission_stiffness_nm_per_rad": (10.0, 40.0),  # the drive belts and gears: half to twice 20 N m/rad
    "simulation.wheel_contact_solref_timeconst_steps": (2.0, 4.0),  # contact softness: as stiff as MuJoCo allows to twice as soft
    # the belts' misalignment, from aligned to the thesis's measured 0.24 and 0.48 degrees (§7.2d)
    "steering.misalignment_deg": ((0.0, 0.0, 0.0), (0.0, 0.24, 0.48)),
    # the tyres' sliding friction: from below the smooth floor's 0.35 to above the carpet's 0.8 (the floor)
    "tyre_friction": (0.3, 0.9),
    # the tyre patches' spin resistance (issue 24): the tile's spin coefficient over its fit's
    # interval (calibration/RESULTS.md), the patch's twist at sliding half to twice the chosen
    # 0.02 rad, and its relaxation length half to twice the chosen 10 mm (model/params.py)
    "tile_spin_m": (0.008641, 0.009676),
    "simulation.patch_spin_compliance_rad": (0.01, 0.04),
    "simulation.patch_relaxation_length_m": (0.005, 0.02),
}
# Not swept: MuJoCo's contact_impratio (a solver setting that makes friction stiff against
# creep, not a belief about the robot: the model card shows the creep it removes) and the
# smooth floor's and carpet's spin (Chapter 8 runs on tile).
# CHOSEN: a parameter "moves" a figure where its rank correlation's p-value is below 5% after
# Bonferroni's correction for the parameters compared (the largest |rho| of several is picked).
SIGNIFICANCE = 0.05
NOT_DISTRIBUTED = ("drift-budget-triangle", "drift-budget-square")  # a budget by cause, not a figure of chance
HEADLINE_PREFIXES = ("nodes", "links", "coverage", "collisions", "mapping_collisions", "complete",
                     "without_correction.", "with_correction.", "final_true_error", "visits_to_settle",
                     "components_after", "links_added", "illegal_links_added", "heading.", "seam_links")


def _headline(metric: str) -> bool:
    return metric.startswith(HEADLINE_PREFIXES)


def plan_distributions(seeds: int = FULL_SEEDS, samples: int = HYPERCUBE_SAMPLES, names: list[str] | None = None,
                       quick: bool = False) -> dict[str, tuple[SweepPlan, SweepPlan]]:
    """The two sweeps of every Chapter 8 experiment (or of ``names``), each checked: over the
    seeds at the committed parameters, and over the hypercube at seed 0. Cheap: `twin reproduce
    --full` makes them before its main job, so that a point that cannot run is said at once."""
    return {name: (check_plan(name, list(range(seeds)), quick=quick),
                   check_plan(name, [0], ranges=PARAMETER_RANGES, samples=samples, quick=quick))
            for name in names or [n for n in SUITE.names(8) if n not in NOT_DISTRIBUTED]}


def run_distributions(out_dir: Path, jobs: int | None, plans: dict[str, tuple[SweepPlan, SweepPlan]],
                      progress: bool = True) -> dict[str, tuple[SweepPlan, list, SweepPlan, list]]:
    """Run :func:`plan_distributions`'s sweeps into ``out_dir/distributions/<name>/``; resumable
    as every sweep is."""
    out: dict = {}
    engine = LocalEngine(jobs)
    for k, (name, (over_seeds, cube)) in enumerate(plans.items()):
        base = out_dir / "distributions" / name
        if progress and (left := time_left_text(out_dir, plans, engine.jobs)):
            print(f"distributions: {left}", file=sys.stderr, flush=True)
        sweeps = f"sweep {2 * k + 1} of {2 * len(plans)}"
        seeded = run_sweep(over_seeds, base / "seeds", engine, progress=progress, label=f"{sweeps}, {name} over seeds")
        sampled = run_sweep(cube, base / "parameters", engine, progress=progress,
                            label=f"sweep {2 * k + 2} of {2 * len(plans)}, {name} over the hypercube")
        out[name] = (over_seeds, seeded.rows, cube, sampled.rows)
    return out


def _complete(folder: Path) -> bool:
    """Whether a run's folder is marked complete (an estimate's count: a sweep checks more)."""
    try:
        return json.loads((folder / MARKER).read_text()).get("status") == "complete"
    except (OSError, ValueError):
        return False


def time_left_text(out_dir: Path, plans: dict[str, tuple[SweepPlan, SweepPlan]], jobs: int) -> str | None:
    """How many of the distributions' runs are done and about how long the rest take: each run
    left at its experiment's time in the main job of ``out_dir`` (its ``run.json``), ``jobs`` at
    a time; None where the main job's times are not there (the sweeps alone)."""
    total = done = 0
    left_s = 0.0
    for name, sweeps in plans.items():
        try:
            each_s = float(json.loads((out_dir / name / "run.json").read_text())["wall_s"])
        except (OSError, ValueError, KeyError, TypeError):
            return None
        for plan, kind in zip(sweeps, ("seeds", "parameters")):
            runs = out_dir / "distributions" / name / kind / "runs"
            finished_here = sum(_complete(runs / spec.key) for spec in plan.specs)
            total, done = total + len(plan.specs), done + finished_here
            left_s += (len(plan.specs) - finished_here) * each_s
    return (f"{done} of {total} runs done; about {_hours(left_s / jobs)} left ({jobs} at a time, each run at its "
            "experiment's time in the main job)")


def runs_record(out_dir: Path, names: list[str]) -> tuple[float, list[str]]:
    """The distributions' cost and origin from their runs' own metrics.json: the sum of their
    wall clocks, and the commits they ran at (with "+local changes" where dirty); the same
    whether this invocation ran them or resumed them from an earlier one."""
    total, commits = 0.0, set()
    for name in names:
        for metrics in (out_dir / "distributions" / name).glob("*/runs/*/metrics.json"):
            run = json.loads(metrics.read_text()).get("run", {})
            total += float(run.get("wall_s", 0.0))
            commits.add(str(run.get("git_commit"))[:10] + ("+local changes" if run.get("git_dirty") else ""))
    return total, sorted(commits)


def distribution_figures(sweeps: dict, bands: dict[str, dict] | None = None) -> dict[str, dict]:
    """Per experiment: how many runs completed, and for each headline figure its value at seed 0,
    its median, quartiles and extremes over the seeds, and the parameter with the largest
    |Spearman rho| over the hypercube with that rho's p-value and whether it is significant
    (SIGNIFICANCE; None where the figure is constant or too few points completed); the first
    collision's visit (:func:`collision_figures`); and ``bands``' per-visit errors over the seeds
    (:func:`visit_band_figures`) where it has them. This dict goes into distributions.json (the
    README's table) and the report."""
    out = {}
    for name, (seed_plan, seed_rows, cube_plan, cube_rows) in sweeps.items():
        complete = [r for r in seed_rows if r["status"] == "complete"]
        cube_complete = [r for r in cube_rows if r["status"] == "complete"]
        default = next((r for r in seed_rows if r["seed"] == 0), {})
        figures = {}
        for metric in (m for m in numeric_metrics(seed_rows, seed_plan) if _headline(m)):
            values = np.array([r[metric] for r in complete], dtype=float)
            q25, median, q75 = np.percentile(values, [25, 50, 75])
            seed0 = default.get(metric)
            parameter, rho, p = _most(metric, cube_complete)
            figures[metric] = {"seed_0": float(seed0) if isinstance(seed0, (int, float)) else None,
                               "median": float(median), "q25": float(q25), "q75": float(q75),
                               "min": float(values.min()), "max": float(values.max()),
                               "moved_most_by": parameter, "rho": rho, "p": p,
                               "significant": p is not None and p < SIGNIFICANCE / len(PARAMETER_RANGES)}
        out[name] = {"seeded_runs": len(seed_rows), "seeded_complete": len(complete),
                     "hypercube_runs": len(cube_rows), "hypercube_complete": len(cube_complete), "figures": figures,
                     "collisions": collision_figures(complete, default)}
        if bands and bands.get(name):
            out[name]["visit_bands"] = bands[name]
    return out


def visit_band_figures(out_dir: Path, names: list[str]) -> dict[str, dict]:
    """Each navigation experiment's per-visit |S_e| and true error over its seeds' runs
    (reports/visit_bands.py), with the plot written beside the sweep as
    ``distributions/<name>/visit_bands.png``; experiments without visits are left out."""
    out = {}
    for name in names:
        folder = out_dir / "distributions" / name
        bands = visit_bands(folder / "seeds" / "runs")
        if bands:
            plot_visit_bands(folder / "visit_bands.png", bands, f"{SUITE[name].title}: the error at each visit over seeds")
            out[name] = bands
    return out


def collision_figures(complete: list[dict], default: dict) -> dict[str, dict]:
    """The visit of a run's first collision is a figure only where the run had one: per such
    figure, how many runs had a collision, the visit at seed 0 (None: none), and the median and
    extremes of the visit over the runs that had one (None where none had)."""
    out = {}
    for metric in sorted({k for r in complete for k in r if k.endswith("collision_visit")}):
        visits = [r[metric] for r in complete if isinstance(r.get(metric), (int, float))]
        out[metric] = {"runs_with": len(visits), "runs": len(complete), "seed_0": default.get(metric),
                       "median": float(np.median(visits)) if visits else None,
                       "min": min(visits) if visits else None, "max": max(visits) if visits else None}
    return out


def seed_0_visit_text(c: dict) -> str:
    """A collision figure's seed-0 value in words."""
    return "none" if c["seed_0"] is None else f"visit {c['seed_0']}"


def collision_text(c: dict) -> str:
    """One collision figure in words."""
    if not c["runs_with"]:
        return f"no collision in {c['runs']} runs"
    return (f"a collision in {c['runs_with']} of {c['runs']} runs, at visit {c['median']:g} (median; "
            f"{c['min']} to {c['max']})")


def distributions_section(figures: dict[str, dict]) -> list[str]:
    """The report's section from :func:`distribution_figures`: per experiment, the headline
    figures over the seeds beside the default run, the parameter that moves each most, the first
    collision's visit, and the per-visit error bands."""
    seeds = max((f["seeded_runs"] for f in figures.values()), default=0)
    points = max((f["hypercube_runs"] for f in figures.values()), default=0)
    lines = ["## Chapter 8 as distributions (`twin reproduce --full`)", "",
             f"Each Chapter 8 experiment over {seeds} seeds at the calibrated parameters, and over "
             f"{points} points of a Latin hypercube of the unknowns that drive odometric drift: "
             + ", ".join(f"`{p}` {_fmt(lo)} to {_fmt(hi)}" for p, (lo, hi) in PARAMETER_RANGES.items())
             + ". Spearman's rank correlation over the hypercube says which moves a figure most, with its "
             f"p-value; the parameter is named as moving it only where p is below {SIGNIFICANCE:g} / "
             f"{len(PARAMETER_RANGES)} (Bonferroni's correction for the {len(PARAMETER_RANGES)} compared); "
             "a tuple range is ranked by its largest element.", ""]
    for name, found in figures.items():
        lines += [f"### {SUITE[name].title}", "",
                  f"{found['seeded_complete']} of {found['seeded_runs']} seeded runs and "
                  f"{found['hypercube_complete']} of {found['hypercube_runs']} hypercube runs complete; "
                  f"folder `distributions/{name}/`.", "",
                  *markdown_table(FIGURE_HEADER, [figure_row(metric, v) for metric, v in found["figures"].items()])]
        if found.get("collisions"):
            lines += [""] + [f"- {metric}: {collision_text(c)}; seed 0: {seed_0_visit_text(c)}"
                             for metric, c in found["collisions"].items()]
        lines += ["", f"![{name} over seeds](distributions/{name}/seeds/summary.png)", ""]
        if found.get("visit_bands"):
            lines += [f"![{name}: the error at each visit over seeds](distributions/{name}/visit_bands.png)", ""]
    return lines


FIGURE_HEADER = ("figure", "seed 0", "median", "interquartile range", "min to max", "moved most by (rho, p)")


def figure_value(name: str, value: float | None) -> str:
    """A distributed figure in words: distances in cm, coverage to 2 places ("-" for none)."""
    if value is None:
        return "-"
    if name.endswith("_m"):
        return f"{100 * value:.1f} cm"
    return f"{value:.2f}" if name == "coverage" else f"{value:.4g}"


def figure_row(name: str, figure: dict) -> tuple[str, ...]:
    """One figure's row (FIGURE_HEADER) in the report's section and the README's table."""
    show = lambda x: figure_value(name, x)  # noqa: E731
    return (name, show(figure["seed_0"]), show(figure["median"]), f"{show(figure['q25'])} to {show(figure['q75'])}",
            f"{show(figure['min'])} to {show(figure['max'])}", moved_most_text(figure))


def collision_row(name: str, collisions: dict) -> tuple[str, ...]:
    """The first collision's visit as a row of the same table."""
    return name, seed_0_visit_text(collisions), collision_text(collisions), "-", "-", "-"


def experiment_label(name: str, found: dict) -> str:
    """An experiment's label with how many of its runs completed."""
    return (f"{name} ({found['seeded_complete']}/{found['seeded_runs']} seeds, "
            f"{found['hypercube_complete']}/{found['hypercube_runs']} points)")


def _hours(seconds: float) -> str:
    hours, minutes = divmod(round(seconds / 60), 60)
    return f"{hours} h {minutes:02d} min"


def runs_line(full: dict) -> str:
    """Where a distributions.json came from: its commit, its size, the runs' commits and clocks."""
    p, run = full["provenance"], full["run"]
    commit = (p.get("git_commit") or "no git")[:10] + (" (with local changes)" if p.get("git_dirty") else "")
    return (f"From `twin reproduce --full` at commit {commit}, {full['written_utc'][:10]}: {run['seeds']} seeds "
            f"and {run['hypercube_samples']} hypercube points per experiment, {run['runs']} runs (made at "
            f"{', '.join(run['runs_commits'])}) whose own clocks add up to {_hours(run['runs_wall_s'])}, about "
            f"{_hours(run['runs_wall_s'] / run['jobs'])} with {run['jobs']} at a time (`results/distributions.json`).")


def moved_most_text(figure: dict) -> str:
    """A figure's "moved most by" cell: the parameter with its rho and p-value where that is
    significant (SIGNIFICANCE), the largest |rho| marked "none significant" where it is not, or why
    there is none. A figure of the earlier file without a p-value shows its rho alone."""
    if figure["moved_most_by"] is None:
        return "none (constant over the hypercube)" if figure["rho"] == 0.0 else "-"
    if figure.get("p") is None:
        return f"`{figure['moved_most_by']}` ({figure['rho']:+.2f})"
    said = f"({figure['rho']:+.2f}, p = {figure['p']:.2g})"
    if figure["significant"]:
        return f"`{figure['moved_most_by']}` {said}"
    return f"none significant (largest: `{figure['moved_most_by']}` {said})"


def _fmt(bound) -> str:
    return "(" + ", ".join(f"{v:g}" for v in bound) + ")" if isinstance(bound, tuple) else f"{bound:g}"


def _most(metric: str, rows: list[dict]) -> tuple[str | None, float | None, float | None]:
    """The parameter with the largest |Spearman rho| against ``metric`` over the hypercube, that
    rho and its p-value (the test that rho is 0); (None, 0.0, None) for a constant figure,
    (None, None, None) with under 4 complete points."""
    if len(rows) < 4:
        return None, None, None
    y = np.array([r.get(metric, np.nan) for r in rows], dtype=float)
    if not np.all(np.isfinite(y)):
        return None, None, None
    if np.ptp(y) == 0:
        return None, 0.0, None
    best: tuple[str | None, float | None, float | None] = (None, None, None)
    for path in PARAMETER_RANGES:
        found = spearmanr([range_position(r[path]) for r in rows], y)
        if np.isfinite(found.statistic) and abs(found.statistic) > abs(best[1] or 0.0):
            best = (path, float(found.statistic), float(found.pvalue))
    return best
