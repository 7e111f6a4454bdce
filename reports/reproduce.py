"""The main job: reproduce what the twin can reproduce today into one report folder.

Today that is the model (its summary beside the thesis's figures, renders of the robot and of
each arena), the drive loop's linear design model beside the thesis's predictions, the Ch 4 and
Ch 5 simulations (2-D simulator), the Chapter 7 hardware tests (with the bands of
the predictions that depend on the fit, `twin bands`'s results/bands.json), the Chapter 8 mapping and
navigation runs, the `drive-square` demo run on the whole twin; and the twin's speed, apart.

The experiments (and the calibration check) are independent runs, so they run ``jobs`` at a
time in separate processes (experiments/engine.py); the report is assembled from their
metrics afterwards and is the same, byte for byte, whatever ``jobs`` is. The speed of the twin
is a measurement of this machine at this moment, not a result: it goes to ``speed.md`` and
``speed.json`` beside the report, measured alone after the runs.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from calibration.bands import read_bands
from calibration.targets import check_all
from controllers.design import design_report, root_locus_figure
from experiments.engine import default_jobs
from experiments.output import FolderLock, check_not_committed, check_writable
from experiments.runner import Results
from model.arenas import ARENAS
from model.fitted import source_checkout
from model.scene import load_scene
from model.summary import format_summary, scene_summary
from reports.chapters import bands_section, calibration_check_section, chapter_section, experiments_of
from reports.distributions import (FULL_SEEDS, HYPERCUBE_SAMPLES, distribution_figures, distributions_section,
                                  plan_distributions, run_distributions, runs_record, visit_band_figures)
from reports.front_matter import arenas_section, closing_sections, design_section, opening_section
from reports.summary import build_distributions, build_summary, write_summary
from twin.bench import as_rows, benchmark
from twin.render import render_frame, save_png


def _progress(enabled: bool, message: str) -> None:
    if enabled:
        print(message, file=sys.stderr, flush=True)


AVAILABLE_CHAPTERS = (4, 5, 7, 8)


LONGEST_FIRST = (8, 4, 5, 7, None)  # Chapter 8's runs set the wall time: start them first


def experiments_for(chapters: tuple[int, ...]) -> list[str]:
    """The experiments a report of these chapters needs (the demonstrations too), the longest first."""
    return [name for chapter in LONGEST_FIRST if chapter is None or chapter in chapters
            for name in experiments_of(chapter)]


def run_experiments(results: Results, chapters: tuple[int, ...], jobs: int) -> tuple[list, dict] | None:
    """Every run the report needs, ``jobs`` at a time: the experiments and, for Chapter 7, the
    calibration check (returned)."""
    names = experiments_for(chapters)
    if jobs <= 1:
        results.run_all(names, 1)
        return calibration_check() if 7 in chapters else None
    extra = {"calibration-check": calibration_check} if 7 in chapters else {}
    return results.run_all(names, jobs, extra).get("calibration-check")


def committed_bands() -> dict | None:
    """`twin bands`'s results/bands.json of the source checkout, or None (none written, or an
    installed package: the report says so)."""
    root = source_checkout()
    return None if root is None else read_bands(root / "results" / "bands.json")


def calibration_check() -> tuple[list, dict]:
    """The calibration targets measured with the committed parameter set (no fit): the
    targets and the fitted values they were measured with."""
    targets, fitted, _ = check_all(fit=False)
    return targets, fitted


def reproduce(out_dir: Path, progress: bool = True, chapters: tuple[int, ...] = AVAILABLE_CHAPTERS,
              quick: bool = False, jobs: int | None = None, full: bool = False,
              update_committed: bool = False, full_seeds: int = FULL_SEEDS, full_points: int = HYPERCUBE_SAMPLES) -> Path:
    """Write ``report.md`` (the model, the design model, the chapters asked for, the demo),
    ``summary.json`` (every headline figure, with the commit, date and machine; its time is the
    main job's, without `--full`'s distributions), with ``full`` ``distributions.json``,
    ``model_summary.json``, the renders and ``speed.md`` into ``out_dir``; ``jobs`` runs at a
    time (default: the machine's cores); ``full_seeds`` seeds and ``full_points`` hypercube points
    per Chapter 8 experiment for the distributions. The source tree's committed ``results/`` only with
    ``update_committed``; one reproduction at a time into a folder."""
    unknown = sorted(set(chapters) - set(AVAILABLE_CHAPTERS))
    if unknown:
        raise ValueError(f"chapter(s) {unknown} are not reproduced yet; available: "
                         f"{', '.join(map(str, AVAILABLE_CHAPTERS))}")
    jobs = default_jobs() if jobs is None else jobs
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a whole number of at least 1, got {jobs!r}")
    for name, value, least in (("full_seeds", full_seeds, 2), ("full_points", full_points, 4)):
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ValueError(f"{name} must be a whole number of at least {least}, got {value!r}")
    out_dir = Path(out_dir)
    check_not_committed(out_dir, update_committed)
    check_writable(out_dir)
    # every sweep point checked before the main job, so that one that cannot run is said at once
    plans = plan_distributions(full_seeds, full_points) if full and 8 in chapters else None
    with FolderLock(out_dir):
        return _reproduce(out_dir, progress, chapters, quick, jobs, plans)


def _reproduce(out_dir: Path, progress: bool, chapters: tuple[int, ...], quick: bool, jobs: int,
               plans: dict | None) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    steps = 1 + len(ARENAS)  # then the design model, the demo, the benchmark
    _progress(progress, f"[1/{steps}] model summary")
    scene = load_scene("open", "tile")
    summary = scene_summary(scene)
    (out_dir / "model_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    save_png(render_frame(scene), out_dir / "robot.png")
    images = []
    for k, name in enumerate(ARENAS, start=2):
        _progress(progress, f"[{k}/{steps}] render arena {name}")
        arena_scene = load_scene(name, "tile")
        file = f"arena_{name}.png"
        save_png(render_frame(arena_scene, view="arena", width=800, height=600), out_dir / file)
        images.append((name, arena_scene.arena.description, file))

    lines = opening_section(summary, scene.params) + arenas_section(images)
    _progress(progress, "design model of the drive loop")
    design = design_report()
    root_locus_figure("2").savefig(out_dir / "root_locus_case2.png", dpi=110)
    lines += design_section(design, "root_locus_case2.png")

    results = Results(out_dir, seed=0, quick=quick, progress=progress)
    _progress(progress, f"the experiments, {jobs} at a time")
    calibration = run_experiments(results, chapters, jobs)
    for chapter in (4, 5, 7, 8):
        if chapter in chapters:
            section = chapter_section(results, chapter)
            if chapter == 7:  # the calibration check opens the hardware tests, the bands close them
                section[2:2] = calibration_check_section(*calibration)
                section += bands_section(committed_bands(), results)
            lines += section
    distributions, distributions_s = None, 0.0
    if plans is not None:
        seeds, points = (len(plan.specs) for plan in next(iter(plans.values())))
        _progress(progress, f"Chapter 8 as distributions (--full): sweeps over {seeds} seeds and {points} parameter points")
        began = time.perf_counter()
        sweeps = run_distributions(out_dir, jobs, plans, progress)
        distributions = distribution_figures(sweeps, visit_band_figures(out_dir, list(sweeps)))
        distributions_s = time.perf_counter() - began
        cost_s, commits = runs_record(out_dir, list(distributions))
        lines += distributions_section(distributions)
    lines += chapter_section(results, None)
    lines += closing_sections(summary)
    report = out_dir / "report.md"
    report.write_text("\n".join(lines))
    # both documents built before either is written: writing one changes a tracked file, which
    # the other's provenance would read as local changes
    documents = {"summary.json": build_summary(results, experiments_for(chapters), summary, design, calibration,
                                               quick, jobs, time.perf_counter() - start - distributions_s)}
    if distributions is not None:
        documents["distributions.json"] = build_distributions(distributions, jobs, cost_s, commits)
    for file, document in documents.items():
        write_summary(out_dir / file, document)
    _progress(progress, "speed of the twin (twin bench)")
    write_speed(out_dir, benchmark(1.0) if quick else benchmark())
    print(format_summary(summary))
    _progress(progress, f"done in {time.perf_counter() - start:.1f} s")
    return report


def write_speed(out_dir: Path, bench: dict) -> None:
    """``speed.json`` and ``speed.md``: the benchmark's figures as measured."""
    (out_dir / "speed.json").write_text(json.dumps(bench, indent=2) + "\n")
    lines = ["# Speed of the twin (`twin bench`, this machine, this run)", "",
             f"Medians over {bench['rounds']} rounds of {bench['simulated_s']:g} simulated seconds; ratios within a round.",
             "", "| measure | value |", "| --- | --- |"]
    lines += [f"| {name} | {value} |" for name, value in as_rows(bench)]
    (out_dir / "speed.md").write_text("\n".join(lines) + "\n")
