"""A chapter of the report, assembled from its experiments' declarations (experiments/registry.py):
each section's heading is the experiment's title, its lines the experiment's own report function
of its typed result."""

from __future__ import annotations

from calibration.targets import TargetResult, format_results
from experiments.registry import CHAPTERS, SUITE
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
