"""The README's result tables, rendered from a `twin reproduce` run's ``summary.json``: their
layout only.

Every number in these tables comes from the summary (the committed copy is
``results/summary.json``), the Chapter 8 distributions from `twin reproduce --full`'s
``results/distributions.json``, the Chapter 7 bands from `twin bands`'s ``results/bands.json``.
Every row is worded where its figures are made, and the report's sections use the same words:
the Chapter 4, 5, 7 and 8 rows by the experiments' comparisons with the thesis, declared beside
``@SUITE.add`` (experiments/figures.py), the 2-D simulator beside the twin by that experiment's
side-by-side declaration, the design's cases by controllers/design.py, the calibration targets by
calibration/targets.py, the bands' provenance by calibration/bands.py, the distributions by
reports/distributions.py and the model by reports/model_table.py.
In the README each table stands between ``<!-- table: NAME -->`` and ``<!-- end table -->``.

    python -m reports.readme            # rewrite the README's tables from results/*.json
    python -m reports.readme --check    # exit 1 (and say which) if a table differs

Both read and write the checkout in the current folder (``README.md``, ``results/``), not the
folder the package was installed into; run them from the project's checkout, or name the files.

tests/test_readme.py runs the check, so a README edited by hand, or a summary changed without
its tables, fails the test suite. Every figure read by path is first checked against its
experiment's result type (experiments.figures.check_figure_path), so a field renamed in the code
fails the render at once, though the committed summary still holds the old name.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Callable

from calibration.bands import is_current, provenance_words, read_bands
from calibration.targets import COMPARISON_HEADER, comparison_row
from experiments.figures import Comparison, check_figure_path, markdown_table
from experiments.registry import SUITE
from model.params import DEFAULT_PARAMS
from reports.distributions import FIGURE_HEADER, collision_row, experiment_label, figure_row, runs_line
from reports.front_matter import design_table as _design_table
from reports.model_table import model_table as _model_table

README = Path("README.md")  # relative to the checkout it is run in
SUMMARY = Path("results") / "summary.json"
DISTRIBUTIONS = Path("results") / "distributions.json"  # `twin reproduce --full`'s, where it has run
BANDS = Path("results") / "bands.json"  # `twin bands`'s, where it has run
BLOCK = re.compile(r"(<!-- table: (?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(<!-- end table -->)", re.S)


class Figures:
    """Reads a summary: ``e(name, path)`` an experiment's figure, ``target(name)`` a calibration row;
    ``full``: `twin reproduce --full`'s distributions.json, or None; ``bands``: `twin bands`'s
    bands.json, or None (``band(name, path)`` one figure's)."""

    def __init__(self, summary: dict, full: dict | None = None, bands: dict | None = None):
        self.summary = summary
        self.full = full
        self.bands = bands

    def band(self, experiment: str, path: str) -> dict | None:
        """One figure's band from bands.json, or None where the file has no such figure."""
        check_figure_path(SUITE[experiment].result_type, path)
        return ((self.bands or {}).get("bands", {}).get(experiment) or {}).get(path)

    def e(self, experiment: str, path: str):
        check_figure_path(SUITE[experiment].result_type, path)  # a renamed field fails here, not at the next run
        try:
            return self.summary["experiments"][experiment][path]
        except KeyError:
            raise KeyError(f"summary.json has no figure {path!r} of {experiment!r}: run `twin reproduce` "
                           "(every chapter) and copy its summary.json to results/") from None

    def has(self, experiment: str, path: str) -> bool:
        """Whether the summary holds that figure of that experiment."""
        return path in self.summary.get("experiments", {}).get(experiment, {})

    def target(self, name: str) -> dict:
        rows = self.summary.get("calibration") or {}
        found = [row for key, row in rows.items() if key.startswith(name)]
        if not found:
            raise KeyError(f"summary.json has no calibration target starting {name!r}")
        return found[0]


def provenance_line(summary: dict) -> list[str]:
    p = summary["provenance"]
    commit = (p.get("git_commit") or "no git")[:10] + (" (with local changes)" if p.get("git_dirty") else "")
    machine = p["machine"]
    return [f"From `twin reproduce` at commit {commit}, {summary['written_utc'][:10]}, on {machine['system']} "
            f"{machine['machine']}, Python {p['python']}, MuJoCo {p['versions'].get('mujoco')}; seed "
            f"{summary['run']['seed']}{', quick' if summary['run']['quick'] else ''}; the experiments and the report "
            f"took {summary['run']['wall_s']:.0f} s with {summary['run']['jobs']} at a time (`results/summary.json`)."]


def model_table(f: Figures) -> list[str]:
    return _model_table(f.summary["model"], DEFAULT_PARAMS)


def design_table(f: Figures) -> list[str]:
    return _design_table(f.summary["design"])


def calibration_table(f: Figures) -> list[str]:
    return markdown_table(COMPARISON_HEADER, [comparison_row(name, entry)
                                      for name, entry in (f.summary.get("calibration") or {}).items()])


BAND_MISSING, BAND_STALE = "missing", "stale"


def _band_cell(f: Figures, experiment: str, parts: tuple) -> str:
    """A band cell: each (label, figures, format) of ``experiment`` as 'label LOW to HIGH / ...' over
    the fit's confidence region (5th to 95th percentile); "missing" without bands.json or a figure,
    "stale" where the bands' seed 0 is not the summary's (they were made at other code)."""
    if f.bands is None:
        return BAND_MISSING
    cells = []
    for label, paths, show in parts:
        ranges = []
        for path in paths:
            b = f.band(experiment, path)
            if b is None:
                return BAND_MISSING
            if not is_current(b, f.e(experiment, path)):
                return BAND_STALE
            low, high = show(b["p5"]), show(b["p95"])
            ranges.append(low if low == high else f"{low} to {high}")
        cells.append(f"{label} " + " / ".join(ranges))
    return "; ".join(cells)


def comparisons(f: Figures, *chapters: int) -> list[tuple[str, Comparison, tuple[str, str, str]]]:
    """Every comparison the chapters' experiments declare (experiments/figures.py), in the suite's
    order: the experiment, the declaration and its row worded from the summary's figures."""
    return [(name, c, row) for chapter in chapters for name in SUITE.names(chapter)
            for c, row in experiment_rows(f, name)]


def experiment_rows(f: Figures, name: str) -> list[tuple[Comparison, tuple[str, str, str]]]:
    """One experiment's comparisons with their rows worded from the summary's figures."""
    experiment = SUITE[name]
    reader = experiment.reader(f.summary.get("experiments", {}).get(name, {}))
    return [(c, c.row(reader)) for c in experiment.comparisons]


def bands_line(f: Figures) -> list[str]:
    """Where the Chapter 7 table's bands come from (nothing without bands.json: its cells say so)."""
    return [] if f.bands is None else [provenance_words(f.bands), ""]


def chapter_7_table(f: Figures) -> list[str]:
    rows = [(*row, _band_cell(f, name, c.band) if c.band else "-") for name, c, row in comparisons(f, 7)]
    return bands_line(f) + markdown_table(("test", "thesis", "twin (seed 0)", "band over the fit's confidence region (`twin bands`)"),
                                  rows)


def chapters_4_5_table(f: Figures) -> list[str]:
    return markdown_table(("simulation", "thesis", "2-D simulator"), [row for _, _, row in comparisons(f, 4, 5)])


def side_by_side_table(name: str) -> Callable[[Figures], list[str]]:
    """The README's table of experiment ``name``'s runs side by side (its declaration)."""
    def render(f: Figures) -> list[str]:
        experiment = SUITE[name]
        header, rows = experiment.side_by_side.table(experiment.reader(f.summary["experiments"].get(name, {})))
        return markdown_table(header, rows)

    return render


def chapter_8_table(f: Figures) -> list[str]:
    return markdown_table(("experiment", "thesis", "twin"), [row for _, _, row in comparisons(f, 8)])


# the figures of each Chapter 8 experiment the README's distribution table shows (the report has all)
DISTRIBUTED_FIGURES = ("nodes", "coverage", "collisions", "seam_links", "mapping_collisions", "links_added",
                       "seam_links_before", "seam_links_after", "final_true_error_m",
                       "visits_to_settle", "without_correction.visits", "without_correction.max_estimated_error_m",
                       "without_correction.max_true_error_m", "with_correction.visits",
                       "with_correction.max_estimated_error_m", "with_correction.max_true_error_m",
                       "heading.rms_error_deg", "heading.rms_residual_deg")


def _suite_order(name: str) -> tuple[int, str]:
    """Chapter 8's experiments in the suite's order (the file's keys are sorted)."""
    names = SUITE.names(8)
    return (names.index(name), name) if name in names else (len(names), name)


def chapter_8_distributions_table(f: Figures) -> list[str]:
    header = ("experiment", *FIGURE_HEADER)
    if f.full is None:
        return markdown_table(header, [("-", "no results/distributions.json: `twin reproduce --full` writes it",
                                        "-", "-", "-", "-", "-")])
    rows = []
    for name, d in sorted(f.full["distributions"].items(), key=lambda item: _suite_order(item[0])):
        found = [figure_row(figure, d["figures"][figure]) for figure in DISTRIBUTED_FIGURES if figure in d["figures"]]
        found += [collision_row(figure, c) for figure, c in d.get("collisions", {}).items()]
        rows += [(experiment_label(name, d) if k == 0 else "", *row) for k, row in enumerate(found)]
    return [runs_line(f.full), ""] + markdown_table(header, rows)


TABLES: dict[str, Callable[[Figures], list[str]]] = {
    "provenance": lambda f: provenance_line(f.summary),
    "model": model_table,
    "design": design_table,
    "calibration": calibration_table,
    "chapter-7": chapter_7_table,
    "chapters-4-5": chapters_4_5_table,
    "compare-2d-twin": side_by_side_table("compare-2d-twin"),
    "chapter-8": chapter_8_table,
    "chapter-8-distributions": chapter_8_distributions_table,
}


def render(readme: str, summary: dict, full: dict | None = None, bands: dict | None = None) -> str:
    """The README with every table block rendered from ``summary`` (and `--full`'s ``full``,
    `twin bands`'s ``bands``)."""
    figures = Figures(summary, full, bands)
    unknown = [m["name"] for m in BLOCK.finditer(readme) if m["name"] not in TABLES]
    if unknown:
        raise KeyError(f"the README names tables no renderer knows: {unknown}; known: {', '.join(TABLES)}")
    return BLOCK.sub(lambda m: m.group(1) + "\n".join(TABLES[m["name"]](figures)) + "\n" + m.group(4), readme)


def differing_tables(readme: str, summary: dict, full: dict | None = None, bands: dict | None = None) -> list[str]:
    rendered = {m["name"]: m["body"] for m in BLOCK.finditer(render(readme, summary, full, bands))}
    return [m["name"] for m in BLOCK.finditer(readme) if m["body"] != rendered[m["name"]]]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reports.readme", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if a table differs from the summary")
    parser.add_argument("--summary", type=Path, default=SUMMARY)
    parser.add_argument("--distributions", type=Path, default=DISTRIBUTIONS,
                        help="`twin reproduce --full`'s distributions.json (its table says so where it is missing)")
    parser.add_argument("--bands", type=Path, default=BANDS,
                        help="`twin bands`'s bands.json (the Chapter 7 table's band cells say so where it is missing)")
    parser.add_argument("--readme", type=Path, default=README)
    args = parser.parse_args(argv)
    try:
        summary = json.loads(args.summary.read_text())
        full = json.loads(args.distributions.read_text()) if args.distributions.exists() else None
        bands = read_bands(args.bands)
    except (OSError, ValueError) as error:
        print(f"reports.readme: error: cannot read {args.summary}, {args.distributions} or {args.bands}: {error} "
              "(run it from "
              "the project's checkout, or name the files)", file=sys.stderr)
        return 2
    try:
        readme = args.readme.read_text()
    except OSError as error:
        print(f"reports.readme: error: cannot read {args.readme} ({error.strerror}): run it from the project's "
              "checkout or name the file with --readme", file=sys.stderr)
        return 2
    if args.check:
        differing = differing_tables(readme, summary, full, bands)
        if differing:
            print(f"reports.readme: the README's tables {differing} differ from {args.summary}; "
                  "run `python -m reports.readme`", file=sys.stderr)
            return 1
        return 0
    args.readme.write_text(render(readme, summary, full, bands))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
