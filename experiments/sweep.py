"""`twin sweep`: one experiment over seeds and parameter values, run in parallel, resumable.

A sweep is the grid of run specs (experiments/spec.py): every seed, times every combination
of the ``--set PATH=V1,V2,...`` values, times (with ``--sample PATH=LOW:HIGH --samples N``) N
points of a Latin hypercube over the ranges. Each spec runs into ``OUT/runs/<spec key>/`` (a
normal run folder: run.json, metrics.json with its provenance, plots); a rerun skips the specs
whose folder holds a complete run of the same spec, so an interrupted sweep goes on where it
stopped. A run that fails is recorded with its error and does not stop the others.

Written into OUT: ``runs.csv`` (one row per run: the spec, its status and every scalar figure of
its result) and the same table as ``runs.parquet`` where pyarrow is installed (the ``parquet``
extra; without it one line says so), ``summary.md`` (each figure's median, interquartile range
and extremes per parameter value), ``plots/`` (per figure: a box and strip per parameter value
beside its histogram) and ``summary.png`` (every figure that varies, a box and a dot per run, together).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import sys
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from experiments.output import MARKER, FolderLock, check_not_committed, check_writable, write_json_atomic
from experiments.registry import flat_figures, get_experiment
from experiments.runner import read_result, run_experiment
from experiments.spec import RunSpec, SpecError, check_overrides, parse_assignment

ROW_FIELDS = ("run", "experiment", "seed", "status", "error")
MAX_SUMMARY_PLOTS = 12  # CHOSEN: the figures in summary.png (a 4 x 3 grid stays legible)


class SweepError(ValueError):
    """A sweep that cannot start (the message says why); nothing has been written."""


def parse_seeds(text: str) -> list[int]:
    """``0:32`` (0 to 31), ``5`` or ``0,3,7``; each mistake named (an empty range, a negative or
    repeated seed)."""
    try:
        ends = [int(part) for part in text.split(":", 1)] if ":" in text else None
        seeds = list(range(*ends)) if ends else [int(part) for part in text.split(",")]
    except ValueError:
        raise SweepError(f"--seeds is START:STOP (as 0:32), a seed, or seeds with commas, got {text!r}") from None
    if ends and ends[1] <= ends[0]:
        raise SweepError(f"--seeds START:STOP runs the seeds START to STOP - 1, so STOP must be above START, "
                         f"got {text!r}")
    negative = [s for s in seeds if s < 0]
    if negative:
        raise SweepError(f"--seeds: a seed is a whole number of at least 0, got {negative[0]} in {text!r}")
    repeated = sorted({s for s in seeds if seeds.count(s) > 1})
    if repeated:
        raise SweepError(f"--seeds: seed {repeated[0]} is given twice in {text!r}")
    return seeds


def split_values(text: str) -> list[str]:
    """Values separated by commas, a parenthesised tuple counting as one:
    ``0.1,0.2`` -> two values; ``(0,0,0),(0,0.24,0.48)`` -> two tuples."""
    values, depth, current = [], 0, ""
    for char in text:
        if char == "(":
            depth += 1
        elif char == ")":
            depth -= 1
            if depth < 0:
                raise SweepError(f"unbalanced parentheses in {text!r}")
        if char == "," and depth == 0:
            values.append(current.strip())
            current = ""
        else:
            current += char
    if depth:
        raise SweepError(f"unbalanced parentheses in {text!r}")
    return values + [current.strip()]


def parse_grid(assignments: list[str]) -> dict[str, list[str]]:
    """``PATH=V1,V2,...`` for each ``--set``: the values to sweep, in order (a tuple-valued
    parameter's values in parentheses: ``steering.misalignment_deg=(0,0,0),(0,0.24,0.48)``)."""
    grid: dict[str, list[str]] = {}
    for text in assignments:
        path, values = parse_assignment(text)
        if path in grid:
            raise SweepError(f"--set {path} is given twice")
        grid[path] = split_values(values)
        if any(not v for v in grid[path]):
            raise SweepError(f"--set {text!r}: an empty value")
    return grid


Bound = float | tuple[float, ...]


def _bound(text: str) -> Bound:
    """One end of a range: a number, or a tuple in parentheses, (0,0.24,0.48)."""
    text = text.strip()
    if text.startswith("("):
        return tuple(float(v) for v in text.strip("()").split(","))
    return float(text)


def parse_ranges(assignments: list[str]) -> dict[str, tuple[Bound, Bound]]:
    """``PATH=LOW:HIGH`` for each ``--sample``; LOW and HIGH may be tuples of one length, and the
    samples then lie on the segment between them, (0,0,0):(0,0.24,0.48)."""
    ranges: dict[str, tuple[Bound, Bound]] = {}
    for text in assignments:
        path, bounds = parse_assignment(text)
        try:
            low, high = (_bound(b) for b in bounds.split(":"))
        except ValueError:
            raise SweepError(f"--sample is PATH=LOW:HIGH (as drive.gearbox_friction_nm=0.05:0.15, or tuples as "
                             f"steering.misalignment_deg=(0,0,0):(0,0.24,0.48)), got {text!r}") from None
        check_range(path, low, high)
        ranges[path] = (low, high)
    return ranges


def check_range(path: str, low: Bound, high: Bound) -> None:
    """A range's ends: finite numbers, LOW below HIGH; or tuples of one length, not equal."""
    if isinstance(low, tuple) or isinstance(high, tuple):
        if not (isinstance(low, tuple) and isinstance(high, tuple) and len(low) == len(high) and low != high
                and all(math.isfinite(v) for v in low + high)):
            raise SweepError(f"--sample {path}: tuple ends must be finite, of one length and differ, got {low}:{high}")
        return
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise SweepError(f"--sample {path}: LOW must be below HIGH, both finite, got {low!r}:{high!r}")


def latin_hypercube(ranges: dict[str, tuple[Bound, Bound]], samples: int, seed: int) -> list[dict[str, Any]]:
    """``samples`` points of a Latin hypercube over ``ranges`` (scipy's, seeded): a tuple range
    takes one coordinate, the fraction of the way from LOW to HIGH."""
    from scipy.stats import qmc

    unit = qmc.LatinHypercube(d=len(ranges), seed=seed).random(samples)
    points = []
    for row in unit:
        point: dict[str, Any] = {}
        for (path, (low, high)), u in zip(ranges.items(), row):
            if isinstance(low, tuple):
                point[path] = tuple(float(f"{a + u * (b - a):.6g}") for a, b in zip(low, high))
            else:
                point[path] = float(f"{low + u * (high - low):.6g}")
        points.append(point)
    return points


def range_position(value: Any) -> float:
    """A sampled value as one number for rank statistics: a tuple by its largest magnitude (the
    samples of a tuple range lie on a segment, so this orders them)."""
    if isinstance(value, str) and value.startswith("("):
        value = _bound(value)
    if isinstance(value, (tuple, list)):
        return float(max(abs(v) for v in value))
    return float(value)


@dataclass(frozen=True)
class SweepPlan:
    experiment: str
    specs: tuple[RunSpec, ...]
    swept: tuple[str, ...]  # the paths that vary, in the order given
    quick: bool = False


def plan_sweep(experiment: str, seeds: list[int], grid: dict[str, list[str]] | None = None,
               ranges: dict[str, tuple[float, float]] | None = None, samples: int | None = None,
               sample_seed: int = 0, quick: bool = False, fixed: list[str] | None = None) -> SweepPlan:
    """Every spec of the sweep, each checked against the parameter tree (SpecError naming the
    path otherwise) before anything runs; ``fixed`` overrides (PATH=VALUE) apply to all."""
    registered = get_experiment(experiment)
    grid, ranges = grid or {}, ranges or {}
    if samples is not None and (isinstance(samples, bool) or samples < 1):
        raise SweepError(f"--samples is the number of points of the Latin hypercube, at least 1, got {samples}")
    if ranges and samples is None:
        raise SweepError("--sample needs --samples N (how many points of the Latin hypercube)")
    if samples and not ranges:
        raise SweepError("--samples needs at least one --sample PATH=LOW:HIGH")
    overlap = set(grid) & set(ranges)
    if overlap:
        raise SweepError(f"{sorted(overlap)} both listed (--set) and sampled (--sample)")
    points = latin_hypercube(ranges, samples, sample_seed) if ranges else [{}]
    combos = [dict(zip(grid, values)) for values in itertools.product(*grid.values())] if grid else [{}]
    base = [parse_assignment(a) for a in (fixed or [])]
    specs = []
    for combo in combos:
        for point in points:
            assignments = base + list(combo.items()) + list(point.items())
            checked = check_overrides(registered, assignments)
            for seed in seeds:
                specs.append(RunSpec(experiment, seed, quick, checked.given))
    return SweepPlan(experiment, tuple(specs), tuple(grid) + tuple(ranges), quick)


def run_spec(spec: RunSpec, folder: Path) -> dict[str, Any]:
    """One run (in a worker): the result's scalar figures, or the run's error raised."""
    result = run_experiment(spec.experiment, folder, seed=spec.seed, quick=spec.quick, rerun=False,
                            progress=False, force=True, overrides=[(p, v) for p, v in spec.overrides])
    return _scalars(flat_figures(result))


def _scalars(figures: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in figures.items() if v is None or isinstance(v, (bool, int, float, str))}


def finished(spec: RunSpec, folder: Path) -> dict[str, Any] | None:
    """The figures of a complete, valid earlier run of ``spec`` in ``folder``, or None."""
    try:
        marker = json.loads((folder / MARKER).read_text())
        metrics = json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    as_written = json.loads(json.dumps(spec.as_json()))  # tuples come back from JSON as lists
    if marker.get("status") != "complete" or metrics.get("run", {}).get("spec") != as_written:
        return None
    try:
        return _scalars(flat_figures(read_result(spec.experiment, folder)))
    except ValueError:
        return None


class SweepProgress:
    """Runs done and failed, and the time left, on one line of stderr (``label`` opens it)."""

    def __init__(self, total: int, skipped: int, enabled: bool = True, label: str = "sweep"):
        self.total, self.skipped, self.enabled, self.label = total, skipped, enabled, label
        self.done = self.failed = 0
        self._start = time.perf_counter()
        self._tty = sys.stderr.isatty()

    def __call__(self, outcome) -> None:
        self.done += 1
        self.failed += not outcome.ok
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self._start
        left = (self.total - self.skipped - self.done) * elapsed / max(self.done, 1)
        line = (f"{self.label}: {self.skipped + self.done}/{self.total} runs ({self.skipped} already done), "
                f"{self.failed} failed, ETA {int(left // 60)}m{int(left % 60):02d}s")
        if self._tty:
            print("\r" + line, end="" if self.skipped + self.done < self.total else "\n", file=sys.stderr, flush=True)
        else:
            print(line + (f"  [{outcome.key}: {outcome.error}]" if outcome.error else ""), file=sys.stderr, flush=True)


@dataclass
class SweepResult:
    out_dir: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    ran: int = 0
    skipped: int = 0

    @property
    def failed(self) -> int:
        return sum(r["status"] != "complete" for r in self.rows)


def check_sweep_folder(out_dir: Path) -> Path:
    """A sweep's folder: not a file, not read-only, not the committed ``results/``."""
    out_dir = Path(out_dir)
    check_not_committed(out_dir)
    check_writable(out_dir)
    return out_dir


def run_sweep(plan: SweepPlan, out_dir: Path, engine, progress: bool = True, label: str = "sweep") -> SweepResult:
    """Run the plan's specs not yet done on ``engine``; write the table, the summary, the plots.
    One sweep at a time into a folder (a second is refused), never the committed ``results/``;
    ``label`` opens its progress line."""
    out_dir = check_sweep_folder(out_dir)
    with FolderLock(out_dir):
        return _run_sweep(plan, out_dir, engine, progress, label)


def _run_sweep(plan: SweepPlan, out_dir: Path, engine, progress: bool, label: str) -> SweepResult:
    runs = out_dir / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out_dir / "sweep.json", {"experiment": plan.experiment, "quick": plan.quick,
                                               "swept": list(plan.swept),
                                               "specs": [s.as_json() for s in plan.specs]})
    figures: dict[str, dict[str, Any] | None] = {}
    errors: dict[str, str] = {}
    tasks = {}
    for spec in plan.specs:
        earlier = finished(spec, runs / spec.key)
        if earlier is not None:
            figures[spec.key] = earlier
        else:
            tasks[spec.key] = partial(run_spec, spec, runs / spec.key)
    result = SweepResult(out_dir, skipped=len(figures))
    bar = SweepProgress(len(plan.specs), len(figures), progress, label)
    for outcome in engine.run(tasks, on_done=bar, keep_going=True):
        result.ran += 1
        figures[outcome.key] = outcome.result
        if outcome.error:
            errors[outcome.key] = outcome.error
    result.rows = [_row(spec, figures.get(spec.key), errors.get(spec.key)) for spec in plan.specs]
    write_tables(out_dir, result.rows, plan)
    write_summary(out_dir / "summary.md", result.rows, plan)
    write_plots(out_dir, result.rows, plan)
    return result


def _row(spec: RunSpec, figures: dict[str, Any] | None, error: str | None) -> dict[str, Any]:
    row = {"run": spec.key, "experiment": spec.experiment, "seed": spec.seed,
           "status": "complete" if figures is not None else "failed", "error": error or ""}
    row.update({path: value for path, value in spec.overrides})
    row.update(figures or {})
    return row


def _columns(rows: list[dict[str, Any]], plan: SweepPlan) -> list[str]:
    fixed = list(ROW_FIELDS) + [p for p in plan.swept]
    seen = {k for r in rows for k in r}
    extra_spec = sorted(k for k in seen if k not in fixed and any(k == p for s in plan.specs for p, _ in s.overrides))
    metrics = sorted(k for k in seen if k not in fixed and k not in extra_spec)
    return fixed + extra_spec + metrics


PARQUET_MISSING = "runs.parquet not written: it needs pyarrow, the parquet extra (pip install '.[parquet]')"


def write_tables(out_dir: Path, rows: list[dict[str, Any]], plan: SweepPlan) -> None:
    """``runs.csv``, and ``runs.parquet`` where pyarrow is installed: one row per run, the same
    columns in both (a stale parquet copy is removed where it cannot be rewritten)."""
    columns = _columns(rows, plan)
    tmp = out_dir / "runs.csv.tmp"
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({c: row.get(c, "") for c in columns})
    tmp.replace(out_dir / "runs.csv")
    try:
        import pyarrow as pa  # optional: the parquet extra
        import pyarrow.parquet as pq
    except ImportError:
        (out_dir / "runs.parquet").unlink(missing_ok=True)
        print(PARQUET_MISSING, file=sys.stderr)
        return
    table = pa.Table.from_pylist([{c: row.get(c) for c in columns} for row in rows])
    pq.write_table(table, out_dir / "runs.parquet.tmp")
    (out_dir / "runs.parquet.tmp").replace(out_dir / "runs.parquet")


def numeric_metrics(rows: list[dict[str, Any]], plan: SweepPlan) -> list[str]:
    """The figures that are numbers in every complete run (not the spec's own columns)."""
    complete = [r for r in rows if r["status"] == "complete"]
    spec_columns = set(ROW_FIELDS) | set(plan.swept) | {p for s in plan.specs for p, _ in s.overrides}
    names = sorted({k for r in complete for k in r} - spec_columns)
    return [n for n in names if complete and all(isinstance(r.get(n), (int, float)) and not isinstance(r.get(n), bool)
                                                 and math.isfinite(r[n]) for r in complete)]


def _groups(rows: list[dict[str, Any]], plan: SweepPlan) -> list[tuple[str, dict[str, list[dict]]]]:
    """For each swept path, the complete runs by its value; without one, all runs together."""
    complete = [r for r in rows if r["status"] == "complete"]
    if not plan.swept:
        return [("all runs (seeds)", {"all": complete})]
    grouped = []
    for path in plan.swept:
        by_value: dict[str, list[dict]] = {}
        for r in complete:
            by_value.setdefault(_label(r.get(path)), []).append(r)
        grouped.append((path, dict(sorted(by_value.items(), key=lambda kv: _sort_key(kv[0])))))
    return grouped


def _label(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _sort_key(label: str):
    try:
        return (0, float(label), label)
    except ValueError:
        return (1, 0.0, label)


def _stats(values: list[float]) -> tuple[float, float, float, float, float]:
    a = np.asarray(values, dtype=float)
    q25, median, q75 = np.percentile(a, [25, 50, 75])
    return float(median), float(q25), float(q75), float(a.min()), float(a.max())


def write_summary(path: Path, rows: list[dict[str, Any]], plan: SweepPlan) -> None:
    metrics = numeric_metrics(rows, plan)
    failed = [r for r in rows if r["status"] != "complete"]
    lines = [f"# Sweep of `{plan.experiment}`{' (quick)' if plan.quick else ''}", "",
             f"{len(rows)} runs: {len(rows) - len(failed)} complete, {len(failed)} failed. Seeds: "
             f"{', '.join(str(s) for s in sorted({r['seed'] for r in rows}))}. Swept: "
             f"{', '.join(plan.swept) or 'the seed only'}. One row per run in `runs.csv` (and `runs.parquet` with the parquet extra).", ""]
    for swept, groups in _groups(rows, plan):
        lines += [f"## By {swept}", "", "| figure | " + swept + " | runs | median | interquartile range | min | max |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for metric in metrics:
            for value, group in groups.items():
                if not group:
                    continue
                median, q25, q75, low, high = _stats([r[metric] for r in group])
                lines.append(f"| {metric} | {value} | {len(group)} | {median:.4g} | {q25:.4g} to {q75:.4g} | "
                             f"{low:.4g} | {high:.4g} |")
        lines.append("")
    if failed:
        lines += ["## Failed runs", "", "| run | error |", "| --- | --- |"]
        lines += [f"| {r['run']} | {r['error'].replace('|', '/')} |" for r in failed]
        lines.append("")
    path.write_text("\n".join(lines))


def write_plots(out_dir: Path, rows: list[dict[str, Any]], plan: SweepPlan) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = numeric_metrics(rows, plan)
    plots = out_dir / "plots"
    plots.mkdir(exist_ok=True)
    swept, groups = _groups(rows, plan)[0]
    varying = [m for m in metrics if len({r[m] for g in groups.values() for r in g}) > 1]
    constant = [m for m in metrics if m not in varying]
    for metric in varying:  # a figure the same in every run is in summary.md; it needs no plot
        fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
        labels = [v for v, g in groups.items() if g]
        data = [[r[metric] for r in groups[v]] for v in labels]
        left.boxplot(data, showfliers=False)
        left.set_xticks(range(1, len(labels) + 1), labels)
        rng = np.random.default_rng(0)  # the strip's jitter only: the same picture every time
        for k, values in enumerate(data, start=1):
            left.plot(k + rng.uniform(-0.12, 0.12, len(values)), values, "o", ms=3, alpha=0.6, color="tab:blue")
        left.set_xlabel(swept)
        left.set_ylabel(metric)
        right.hist([r[metric] for g in groups.values() for r in g], bins="auto", color="tab:blue", alpha=0.8)
        right.set_xlabel(metric)
        right.set_ylabel("runs")
        fig.suptitle(f"{plan.experiment}: {metric} over {sum(map(len, data))} runs", fontsize=10)
        fig.tight_layout()
        fig.savefig(plots / f"{metric.replace('/', '_')}.png", dpi=90)
        plt.close(fig)
    shown = varying[:MAX_SUMMARY_PLOTS]
    if shown:
        cols = min(4, len(shown))
        rows_n = math.ceil(len(shown) / cols)
        fig, axes = plt.subplots(rows_n, cols, figsize=(3.2 * cols, 2.7 * rows_n), squeeze=False)
        labels = [v for v, g in groups.items() if g]
        rng = np.random.default_rng(0)
        for ax, metric in zip(axes.flat, shown):
            data = [[r[metric] for r in groups[v]] for v in labels]
            ax.boxplot(data, showfliers=False, widths=0.5)
            for k, values in enumerate(data, start=1):
                ax.plot(k + rng.uniform(-0.15, 0.15, len(values)), values, "o", ms=3.5, alpha=0.7,
                        color="tab:blue")
            ax.set_xticks(range(1, len(labels) + 1), labels if plan.swept else ["all runs"], fontsize=7)
            ax.set_title(metric, fontsize=8)
            ax.tick_params(labelsize=7)
        for ax in list(axes.flat)[len(shown):]:
            ax.axis("off")
        complete = sum(r["status"] == "complete" for r in rows)
        title = f"Sweep of {plan.experiment}: {complete} runs, one dot each" + (f", by {swept}" if plan.swept else "")
        if constant:
            title += "\nthe same in every run: " + ", ".join(constant)
        fig.suptitle(title, fontsize=9)
        fig.tight_layout()
        fig.savefig(out_dir / "summary.png", dpi=90)
        plt.close(fig)


def check_plan(experiment: str, *args, **kwargs) -> SweepPlan:
    """:func:`plan_sweep`, with a spec error re-raised as a SweepError (nothing written)."""
    try:
        return plan_sweep(experiment, *args, **kwargs)
    except SpecError as error:
        raise SweepError(str(error)) from None
