"""A chapter of the report, assembled from its experiments' declarations (experiments/registry.py):
each section's heading is the experiment's title, its lines the experiment's own report function
of its typed result."""

from __future__ import annotations

import math

from calibration.targets import TargetResult, format_results
from experiments.registry import CHAPTERS, SUITE, flat_figures
from experiments.runner import Results


def experiments_of(chapter: int | None) -> list[str]:
    return SUITE.names(chapter)


def chapter_section(results: Results, chapter: int | None, level: int = 2) -> list[str]:
    """The chapter's heading and each of its experiments' sections, in registration order."""
    lines = [f"{'#' * level} {CHAPTERS[chapter]}", ""]
    for name in experiments_of(chapter):
        experiment = SUITE[name]
        lines += [f"{'#' * (level + 1)} {experiment.title}", "",
                  f"`twin run {name}`; metrics in `{name}/metrics.json`.", ""]
        lines += experiment.section(results.metrics(name)) + [""]
    return lines


def calibration_check_section(results: list[TargetResult], fitted: dict) -> list[str]:
    """The calibration targets measured with the committed parameter set (`twin calibrate
    --check-only`): every figure, the tolerance claimed, met or not."""
    missed = [r.name for r in results if not r.met]
    return ["### The calibration targets (`twin calibrate --check-only`)", "",
            "One parameter set for every experiment; the fitted rows were fitted once (calibration/RESULTS.md), the "
            "checked rows are its predictions. " + ("Not met: " + "; ".join(missed) + "." if missed else "All met."),
            "", "```", format_results(results, fitted), "```", ""]


def bands_section(bands: dict | None, results: Results) -> list[str]:
    """The Chapter 7 predictions over the fit's confidence region (`twin bands`, results/bands.json):
    every figure that varies over the samples, its seed-0 value in this report beside the band;
    "stale" where the bands' seed 0 is not this report's (they were made at other code)."""
    lines = ["### The predictions over the fit's confidence region (`twin bands`)", ""]
    if bands is None:
        return lines + ["No results/bands.json: `twin bands` writes it.", ""]
    run = bands["run"]
    met = bands.get("case_1_target_met")
    lines += [f"{run['samples']} parameter sets drawn from the fit's confidence region (calibration/bands.py; the "
              f"committed set among them), each experiment at seed 0: {run['runs']} runs at commit "
              f"{(bands['provenance'].get('git_commit') or 'no git')[:10]}, {bands['written_utc'][:10]}."
              + (f" {met['samples']} of the {met['of']} sets meet the case-1 target." if met else "")
              + " Figures that do not vary over the sets are left out.", "",
              "| experiment | figure | seed 0 | 5th to 95th percentile | min to max |", "| --- | --- | --- | --- | --- |"]
    for name, figures in bands["bands"].items():
        here = flat_figures(results.metrics(name))
        for figure, b in figures.items():
            if b["min"] == b["max"]:
                continue
            seed_0 = here.get(figure)
            same = isinstance(seed_0, (int, float)) and b["seed_0"] is not None and \
                math.isclose(seed_0, b["seed_0"], rel_tol=1e-9, abs_tol=1e-12)
            shown = f"{b['seed_0']:.4g}" if same else "stale"
            lines.append(f"| {name} | {figure} | {shown} | {b['p5']:.4g} to {b['p95']:.4g} | "
                         f"{b['min']:.4g} to {b['max']:.4g} |")
    return lines + [""]
