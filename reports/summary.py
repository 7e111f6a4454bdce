"""``summary.json``: every headline figure of a `twin reproduce` run, with where it came from
(the commit, the date, the machine). The README's tables are rendered from a committed copy
(reports/readme.py)."""

from __future__ import annotations

import json
from pathlib import Path

from calibration.targets import TargetResult, summary_entry
from experiments.output import now_utc
from experiments.provenance import provenance
from experiments.registry import flat_figures
from experiments.runner import Results

SUMMARY_VERSION = 1


def build_summary(results: Results, names: list[str], model: dict, design: dict,
                  calibration: tuple[list[TargetResult], dict] | None, quick: bool, jobs: int, wall_s: float) -> dict:
    """The summary; ``wall_s`` (the experiments' and the report's wall time with ``jobs`` at a
    time) is the one clock in it, with ``written_utc``."""
    return {
        "summary_version": SUMMARY_VERSION,
        "written_utc": now_utc(),
        "provenance": provenance(),
        "run": {"seed": results.seed, "quick": quick, "jobs": jobs, "wall_s": round(wall_s, 1), "experiments": names},
        "model": model,
        "design": design,
        "calibration": None if calibration is None else {r.name: summary_entry(r) for r in calibration[0]},
        "experiments": {name: flat_figures(results.metrics(name)) for name in names},
    }


def build_distributions(figures: dict, jobs: int, runs_wall_s: float, runs_commits: list[str]) -> dict:
    """``distributions.json``: `twin reproduce --full`'s Chapter 8 distributions
    (reports/distributions.distribution_figures) with where they came from, kept apart from
    ``summary.json`` so that the main job's provenance keeps its own time. ``runs_wall_s``: the
    sum of the distributions' runs' own clocks, and ``runs_commits`` the commits they ran at
    (reports/distributions.runs_record), which a resumed sweep keeps, where this invocation's
    clock and commit would not."""
    return {
        "summary_version": SUMMARY_VERSION,
        "written_utc": now_utc(),
        "provenance": provenance(),
        "run": {"seeds": max((d["seeded_runs"] for d in figures.values()), default=0),
                "hypercube_samples": max((d["hypercube_runs"] for d in figures.values()), default=0), "jobs": jobs,
                "runs": sum(d["seeded_runs"] + d["hypercube_runs"] for d in figures.values()),
                "runs_wall_s": round(runs_wall_s, 1), "runs_commits": runs_commits},
        "distributions": figures,
    }


def write_summary(path: Path, summary: dict) -> None:
    path.write_text(json.dumps(summary, indent=2, sort_keys=True, default=float) + "\n")
