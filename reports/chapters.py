"""A chapter of the report, assembled from its experiments' declarations (experiments/registry.py):
each section's heading is the experiment's title, its lines the experiment's own report function
of its typed result."""

from __future__ import annotations

from calibration.bands import is_current, provenance_words
from calibration.targets import COMPARISON_HEADER, TargetResult, comparison_row, format_results, summary_entry
from experiments.registry import CHAPTERS, SUITE, flat_figures
from experiments.figures import markdown_table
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
            "", *markdown_table(COMPARISON_HEADER, [comparison_row(r.name, summary_entry(r)) for r in results]), "",
            "Each target's tolerance and error, and the fitted values:", "",
            "```", format_results(results, fitted), "```", ""]


def bands_section(bands: dict | None, results: Results) -> list[str]:
    """The Chapter 7 predictions over the fit's confidence region (`twin bands`, results/bands.json):
    every figure that varies over the samples, its seed-0 value in this report beside the band;
    "stale" where the bands' seed 0 is not this report's (they were made at other code)."""
    lines = ["### The predictions over the fit's confidence region (`twin bands`)", ""]
    if bands is None:
        return lines + ["No results/bands.json: `twin bands` writes it.", ""]
    lines += [provenance_words(bands) + " Figures that do not vary over the sets are left out.", "",
              "| experiment | figure | seed 0 | 5th to 95th percentile | min to max |", "| --- | --- | --- | --- | --- |"]
    for name, figures in bands["bands"].items():
        here = flat_figures(results.metrics(name))
        for figure, b in figures.items():
            if b["min"] == b["max"]:
                continue
            shown = f"{b['seed_0']:.4g}" if is_current(b, here.get(figure)) else "stale"
            lines.append(f"| {name} | {figure} | {shown} | {b['p5']:.4g} to {b['p95']:.4g} | "
                         f"{b['min']:.4g} to {b['max']:.4g} |")
    return lines + [""]
