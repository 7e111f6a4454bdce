"""The README's result tables, rendered from a `twin reproduce` run's ``summary.json``.

Every number in these tables comes from the summary (the committed copy is
``results/summary.json``), the Chapter 8 distributions from `twin reproduce --full`'s
``results/distributions.json``, the Chapter 7 bands from `twin bands`'s ``results/bands.json``; the
thesis's column comes from model/thesis.py. The Chapter 4, 5, 7 and 8 tables' rows are the
experiments' own comparisons with the thesis, declared beside ``@SUITE.add`` (experiments/figures.py),
the same rows their report sections open with: this module holds the tables' layout.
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
import math
import re
import sys
from pathlib import Path
from typing import Callable

from calibration.bands import read_bands
from experiments.figures import Comparison, check_figure_path, cm, pct
from experiments.registry import SUITE
from model import thesis
from model.params import DEFAULT_PARAMS
from reports.distributions import collision_text, moved_most_text, seed_0_visit_text
from reports.markdown import table as _table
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
    rows = []
    for case, c in f.summary["design"]["cases"].items():
        t = thesis.DESIGN_PREDICTIONS[case]
        poles = ", ".join(f"{re:.3f}{im:+.3f}j" if im else f"{re:.3f}" for re, im in c["poles"]
                          if abs(re) < 1000 and im >= 0)
        printed = ", ".join(f"{re:g}{im:+g}j" if im else f"{re:g}" for re, im in t["poles"] if im >= 0)
        figures = [f"{k} {t[k]:g}" for k in ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_time_s")
                   if k in t]
        twin = [f"overshoot_pct {c['overshoot_pct']:.2f}"] + [f"{k} {c[k]:.3g}" for k in
                                                              ("settling_time_s", "rise_time_s", "peak_time_s")
                                                              if k in t and c.get(k) is not None]
        rows.append((f"{case} ({c['K']}, {c['A']}, {c['B']})",
                     f"K_c {t['K_c']:g}; poles {printed}; " + "; ".join(figures),
                     f"K_c {c['K_c']:.4f}; poles {poles}; " + "; ".join(twin)))
    return _table(("case (K, A, B)", "thesis (printed)", "twin (exact step of the same loop)"), rows)


def calibration_table(f: Figures) -> list[str]:
    rows = []
    for name, r in (f.summary.get("calibration") or {}).items():
        achieved = "-" if r["achieved"] is None else f"{r['achieved']:.4g}"
        rows.append((name, f"{r['target']:.4g} {r['unit']}", f"{achieved} {r['unit']}",
                     ("met" if r["met"] else "**not met**") + ("" if r["fitted"] else " (predicted)")))
    return _table(("target", "thesis", "twin", ""), rows)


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
            seed_0 = f.e(experiment, path)
            if b["seed_0"] is None or seed_0 is None or not math.isclose(b["seed_0"], seed_0, rel_tol=1e-9,
                                                                         abs_tol=1e-12):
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
    if f.bands is None:
        return []
    p, run = f.bands["provenance"], f.bands["run"]
    commit = (p.get("git_commit") or "no git")[:10] + (" (with local changes)" if p.get("git_dirty") else "")
    met = f.bands.get("case_1_target_met")
    return [f"Bands: the 5th to 95th percentile of each prediction over {run['samples']} parameter sets drawn from the "
            f"fit's confidence region (calibration/RESULTS.json; the committed set among them), from `twin bands` at "
            f"commit {commit}, {f.bands['written_utc'][:10]}, {run['runs']} runs in {run['wall_s']:.0f} s with "
            f"{run['jobs']} at a time (`results/bands.json`)"
            + (f"; {met['samples']} of the {met['of']} sets meet the case-1 target." if met else "."), ""]


def chapter_7_table(f: Figures) -> list[str]:
    rows = [(*row, _band_cell(f, name, c.band) if c.band else "-") for name, c, row in comparisons(f, 7)]
    return bands_line(f) + _table(("test", "thesis", "twin (seed 0)", "band over the fit's confidence region (`twin bands`)"),
                                  rows)


def chapters_4_5_table(f: Figures) -> list[str]:
    return _table(("simulation", "thesis", "2-D simulator"), [row for _, _, row in comparisons(f, 4, 5)])


def compare_table(f: Figures) -> list[str]:
    def cells(side: str) -> tuple[str, ...]:
        g = lambda key: f.e("compare-2d-twin", f"{side}.{key}")  # noqa: E731
        return (f"{g('nodes')}, {g('links')}, {g('coverage'):.2f}", f"{g('path_length_m'):.1f} m",
                cm(g("final_odometric_error_m")), pct(g("valid_reading_fraction")))

    a, b = cells("sim2d"), cells("twin")
    labels = ("nodes, links, coverage", "path driven", "odometric error at the end", "readings valid (EERUF)")
    seconds = f.e("compare-2d-twin", "sim2d.sim_time_s")
    return _table((f"after {seconds:.0f} s", "2-D simulator", "3-D twin"),
                  [(label, x, y) for label, x, y in zip(labels, a, b)])


def chapter_8_table(f: Figures) -> list[str]:
    return _table(("experiment", "thesis", "twin"), [row for _, _, row in comparisons(f, 8)])


# the figures of each Chapter 8 experiment the README's distribution table shows (the report has all)
DISTRIBUTED_FIGURES = ("nodes", "coverage", "collisions", "mapping_collisions", "links_added", "final_true_error_m",
                       "visits_to_settle", "without_correction.visits", "without_correction.max_estimated_error_m",
                       "without_correction.max_true_error_m", "with_correction.visits",
                       "with_correction.max_estimated_error_m", "with_correction.max_true_error_m")


def _figure_value(name: str, value: float) -> str:
    """A distributed figure as the README shows it: distances in cm, coverage to 2 places."""
    if name.endswith("_m"):
        return f"{100 * value:.1f} cm"
    return f"{value:.2f}" if name == "coverage" else f"{value:g}"


def _suite_order(name: str) -> tuple[int, str]:
    """Chapter 8's experiments in the suite's order (the file's keys are sorted)."""
    names = SUITE.names(8)
    return (names.index(name), name) if name in names else (len(names), name)


def _hours(seconds: float) -> str:
    hours, minutes = divmod(round(seconds / 60), 60)
    return f"{hours} h {minutes:02d} min"


def chapter_8_distributions_table(f: Figures) -> list[str]:
    header = ("experiment", "figure", "seed 0", "median", "interquartile range", "min to max", "moved most by (rho)")
    if f.full is None:
        return _table(header, [("-", "no results/distributions.json: `twin reproduce --full` writes it",
                                "-", "-", "-", "-", "-")])
    p, run = f.full["provenance"], f.full["run"]
    commit = (p.get("git_commit") or "no git")[:10] + (" (with local changes)" if p.get("git_dirty") else "")
    lines = [f"From `twin reproduce --full` at commit {commit}, {f.full['written_utc'][:10]}: {run['seeds']} seeds "
             f"and {run['hypercube_samples']} hypercube points per experiment, {run['runs']} runs (made at "
             f"{', '.join(run['runs_commits'])}) whose own clocks "
             f"add up to {_hours(run['runs_wall_s'])}, about {_hours(run['runs_wall_s'] / run['jobs'])} with "
             f"{run['jobs']} at a time (`results/distributions.json`).", ""]
    rows = []
    found = f.full["distributions"]
    for name, d in sorted(found.items(), key=lambda item: _suite_order(item[0])):
        label = (f"{name} ({d['seeded_complete']}/{d['seeded_runs']} seeds, "
                 f"{d['hypercube_complete']}/{d['hypercube_runs']} points)")
        for figure in DISTRIBUTED_FIGURES:
            v = d["figures"].get(figure)
            if v is None:
                continue
            show = lambda x: "-" if x is None else _figure_value(figure, x)  # noqa: E731
            rows.append((label, figure, show(v["seed_0"]), show(v["median"]), f"{show(v['q25'])} to {show(v['q75'])}",
                         f"{show(v['min'])} to {show(v['max'])}", moved_most_text(v)))
            label = ""
        for figure, c in d.get("collisions", {}).items():
            rows.append((label, figure, seed_0_visit_text(c), collision_text(c), "-", "-", "-"))
            label = ""
    return lines + _table(header, rows)


TABLES: dict[str, Callable[[Figures], list[str]]] = {
    "provenance": lambda f: provenance_line(f.summary),
    "model": model_table,
    "design": design_table,
    "calibration": calibration_table,
    "chapter-7": chapter_7_table,
    "chapters-4-5": chapters_4_5_table,
    "compare-2d-twin": compare_table,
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
