"""The `twin` command line.

    twin model info [--json] [--arena NAME] [--floor NAME]
    twin model export --out DIR
    twin render --out frame.png [--arena NAME] [--floor NAME] [--view robot|arena]
    twin design [--json] [--root-locus FILE.png]
    twin calibrate [--json] [--check-only | --write]
    twin list
    twin run EXPERIMENT [--out DIR] [--seed N] [--no-rerun] [--quick] [--set PATH=VALUE]...
    twin sweep EXPERIMENT [--seeds 0:8] [--set PATH=V1,V2]... [--sample PATH=LOW:HIGH --samples N]
               [--jobs N] [--backend local|ray] [--address HOST:PORT] [--out DIR]
    twin view FILE.rrd [--web] [--port N]
    twin bench [--json]
    twin reproduce [--out DIR] [--chapter N] [--jobs N]

A user mistake (an unknown arena, an impossible parameter) is a one-line error and exit
code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Sequence

import twin  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from calibration.targets import check_all, format_results
from controllers.design import design_report, format_design, root_locus_figure
from experiments.output import MARKER, Interrupted, raise_interrupted
from experiments.engine import BACKENDS, EngineError, LocalEngine, check_jobs, make_engine
from experiments.registry import SUITE, get_experiment
from experiments.runner import ExperimentFailed, check_seed, run_experiment
from experiments.sweep import check_plan, parse_grid, parse_ranges, parse_seeds, run_sweep
from model.arenas import ARENAS, FLOOR_TYPES, UnknownNameError
from model.export import export_model
from model.fitted import FITTED_FILE, write_fitted
from model.params import ParameterError
from model.scene import load_scene
from model.summary import format_summary, scene_summary
from reports.reproduce import AVAILABLE_CHAPTERS, reproduce
from twin.bench import as_rows, benchmark, check_arguments
from twin.render import VIEWS, RenderError, render_frame, save_png
from twin.viewer import DEFAULT_WEB_PORT, ViewerError, view

EXIT_USAGE = 2
EXIT_RECORDING_LOST = 3  # the run completed and its metrics are written, but a recording was lost


class _Parser(argparse.ArgumentParser):
    """argparse, but an unknown choice lists what is known in plain words."""

    def error(self, message: str) -> None:  # argparse exits with code 2 as well
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def _add_scene_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--arena", default="open", metavar="NAME",
                        help=f"environment: {', '.join(ARENAS)} (default: open)")
    parser.add_argument("--floor", default="tile", metavar="NAME",
                        help=f"floor type: {', '.join(FLOOR_TYPES)} (default: tile)")


def _cmd_model_info(args: argparse.Namespace) -> int:
    summary = scene_summary(load_scene(args.arena, args.floor))
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    return 0


def _cmd_model_export(args: argparse.Namespace) -> int:
    for path in export_model(Path(args.out), floor=args.floor):
        print(path)
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    if args.view not in VIEWS:
        raise UnknownNameError(f"unknown view {args.view!r}; known views: {', '.join(VIEWS)}")
    if Path(args.out).suffix.lower() != ".png":
        raise ValueError(f"--out must name a .png file, got {args.out!r}")
    scene = load_scene(args.arena, args.floor)
    path = save_png(render_frame(scene, width=args.width, height=args.height, view=args.view), Path(args.out))
    print(path)
    return 0


def _cmd_design(args: argparse.Namespace) -> int:
    if args.root_locus is not None and Path(args.root_locus).suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ValueError(f"--root-locus must name a .png, .svg or .pdf file, got {args.root_locus!r}")
    report = design_report()
    print(json.dumps(report, indent=2) if args.json else format_design(report))
    if args.root_locus:
        path = Path(args.root_locus)
        path.parent.mkdir(parents=True, exist_ok=True)
        root_locus_figure(args.case).savefig(path, dpi=120)
        print(f"root locus: {path}", file=sys.stderr)
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    width = max(len(name) for name in SUITE.names())
    for experiment in SUITE:
        print(f"{experiment.name:<{width}}  {experiment.summary}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    get_experiment(args.experiment)  # a clear error before any work
    if args.out == "":
        raise ValueError("--out must name a folder (got an empty name)")
    out = Path(args.out) if args.out is not None else Path("results") / args.experiment
    try:
        run_experiment(args.experiment, out, seed=args.seed, quick=args.quick, rerun=not args.no_rerun,
                       progress=not args.quiet, force=args.force, overrides=args.overrides)
    except ExperimentFailed as error:
        print(f"twin: run failed: {error}", file=sys.stderr)
        return 1
    print(out / "metrics.json")
    recording = json.loads((out / MARKER).read_text()).get("recording")
    return 0 if recording == "complete" else EXIT_RECORDING_LOST


def _cmd_sweep(args: argparse.Namespace) -> int:
    """Everything is checked (the experiment, every path and value, the engine) before the
    output folder is touched."""
    if args.out == "":
        raise ValueError("--out must name a folder (got an empty name)")
    if args.jobs is not None:
        check_jobs(args.jobs)
    plan = check_plan(args.experiment, parse_seeds(args.seeds), parse_grid(args.grid), parse_ranges(args.sample),
                      args.samples, args.sample_seed, args.quick, args.fix)
    out = Path(args.out) if args.out is not None else Path("results") / "sweeps" / args.experiment
    try:
        engine = make_engine(args.backend, args.jobs, args.address)
    except EngineError as error:
        print(f"twin sweep: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    try:
        if not args.quiet:
            print(f"sweep of {args.experiment}: {len(plan.specs)} runs on the {engine.name} engine, "
                  f"{engine.jobs} at a time, into {out}", file=sys.stderr)
        result = run_sweep(plan, out, engine, progress=not args.quiet)
    finally:
        engine.close()
    print(out / "summary.md")
    if result.failed:
        print(f"twin sweep: {result.failed} of {len(result.rows)} runs failed (their errors are in runs.csv)",
              file=sys.stderr)
        return 1
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    if args.port is not None and not 1 <= args.port <= 65535:
        raise ValueError(f"--port must be a TCP port (1..65535), got {args.port}")
    return view(Path(args.file), web=args.web, web_port=args.port)


def _cmd_bench(args: argparse.Namespace) -> int:
    try:
        check_arguments(args.seconds, args.rounds)
    except ValueError as error:
        print(f"twin bench: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    result = benchmark(args.seconds, args.rounds)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for name, value in as_rows(result):
            print(f"{name:<32} {value}")
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    if args.write and args.check_only:
        raise ValueError("--write writes what a fit found: it cannot go with --check-only")
    engine = LocalEngine(args.jobs)
    if not args.quiet:
        print(f"{'checking' if args.check_only else 'fitting and checking'} the calibration targets on the twin, "
              f"{engine.jobs} trials at a time ...", file=sys.stderr)
    def progress(done: int, total: int) -> None:
        if not args.quiet and (done == total or done % max(1, total // 10) == 0):
            print(f"  friction grid: {done}/{total} trials", file=sys.stderr)

    results, fitted = check_all(fit=not args.check_only, engine=engine, progress=progress)
    if args.write:
        write_fitted(fitted)
        print(f"fitted values written to {FITTED_FILE} (the parameter set reads them)", file=sys.stderr)
    if args.json:
        print(json.dumps({"targets": [dict(vars(r), relative_error=r.relative_error, met=r.met) for r in results],
                          "fitted": fitted}, indent=2))
    else:
        print(format_results(results, fitted))
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    chapters = tuple(args.chapter) if args.chapter else AVAILABLE_CHAPTERS
    if args.out == "":
        raise ValueError("--out must name a folder (got an empty name)")
    if args.jobs is not None and args.jobs < 1:
        print(f"twin reproduce: error: --jobs must be at least 1, got {args.jobs}", file=sys.stderr)
        return EXIT_USAGE
    if args.full and args.quick:
        raise ValueError("--full runs the distributions at the thesis's lengths: it cannot go with --quick")
    report = reproduce(Path(args.out), progress=not args.quiet, chapters=chapters, quick=args.quick, jobs=args.jobs,
                       full=args.full)
    print(report)
    return 0


def _seed(text: str) -> int:
    """--seed: a whole number, at least 0 (argparse's one-line error otherwise, naming --seed)."""
    try:
        return check_seed(int(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"the seed must be a whole number, at least 0, got {text!r}") from None


def package_version() -> str:
    """The installed package's version (from its metadata; pyproject.toml is the one source)."""
    try:
        return importlib.metadata.version("durham-synchro-twin")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree that was not installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="twin", description="Digital twin of Robinson's 1996 Durham synchro-drive robot.")
    parser.add_argument("--version", action="version", version=f"twin {package_version()}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    model = commands.add_parser("model", help="the robot's model: summary and export")
    model_commands = model.add_subparsers(dest="model_command", required=True, parser_class=_Parser)
    info = model_commands.add_parser("info", help="print the model's summary")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    _add_scene_options(info)
    info.set_defaults(func=_cmd_model_info)
    export = model_commands.add_parser("export", help="write the MJCF scenes and the URDF")
    export.add_argument("--out", required=True, metavar="DIR")
    export.add_argument("--floor", default="tile", metavar="NAME",
                        help=f"floor type of the scenes: {', '.join(FLOOR_TYPES)} (default: tile)")
    export.set_defaults(func=_cmd_model_export)

    render = commands.add_parser("render", help="render the robot off-screen to a PNG")
    render.add_argument("--out", required=True, metavar="FILE.png")
    _add_scene_options(render)
    render.add_argument("--view", default="robot", metavar="VIEW", help="robot (default) or arena")
    render.add_argument("--width", type=int, default=960)
    render.add_argument("--height", type=int, default=720)
    render.set_defaults(func=_cmd_render)

    design = commands.add_parser("design", help="the linear design model of the drive loop (§7.2)")
    design.add_argument("--json", action="store_true", help="machine-readable output")
    design.add_argument("--root-locus", metavar="FILE.png", help="also plot the root locus")
    design.add_argument("--case", default="2", choices=["1", "2", "3"], help="the root locus's case (default 2)")
    design.set_defaults(func=_cmd_design)

    listing = commands.add_parser("list", help="list the experiments")
    listing.set_defaults(func=_cmd_list)

    run = commands.add_parser("run", help="run one experiment: metrics.json, plots, recording.rrd, trajectories.csv")
    run.add_argument("experiment", metavar="EXPERIMENT", help="its name (see `twin list`)")
    run.add_argument("--out", metavar="DIR", help="output folder (default: results/EXPERIMENT)")
    run.add_argument("--seed", type=_seed, default=0, help="random seed (default 0); the same seed gives the same numbers")
    run.add_argument("--force", action="store_true", help="replace an output folder that holds other results")
    run.add_argument("--no-rerun", action="store_true",
                     help="do not write the Rerun recording (nor its trajectories.csv)")
    run.add_argument("--quick", action="store_true", help="a shortened variant (for tests)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="overrides",
                     help="override a parameter (drive.gearbox_friction_nm=0.08), the twin's configuration "
                          "(floor=carpet, eeruf.period_s=0.15) or an option (options.seconds=60); repeatable")
    run.set_defaults(func=_cmd_run)

    sweep = commands.add_parser("sweep", help="one experiment over seeds and parameter values, in parallel")
    sweep.add_argument("experiment", metavar="EXPERIMENT", help="its name (see `twin list`)")
    sweep.add_argument("--seeds", default="0:8", help="START:STOP, a seed, or seeds with commas (default 0:8)")
    sweep.add_argument("--set", action="append", default=[], metavar="PATH=V1,V2,...", dest="grid",
                       help="values to sweep a path over (the grid of every --set); repeatable")
    sweep.add_argument("--fix", action="append", default=[], metavar="PATH=VALUE",
                       help="an override every run of the sweep takes; repeatable")
    sweep.add_argument("--sample", action="append", default=[], metavar="PATH=LOW:HIGH",
                       help="a range to sample (a Latin hypercube of --samples points); repeatable")
    sweep.add_argument("--samples", type=int, default=None, metavar="N")
    sweep.add_argument("--sample-seed", type=int, default=0, metavar="N", help="the hypercube's seed (default 0)")
    sweep.add_argument("--jobs", type=int, default=None, metavar="N", help="runs at a time (default: the cores)")
    sweep.add_argument("--backend", default="local", choices=BACKENDS, help="local process pool (default) or ray")
    sweep.add_argument("--address", default=None, metavar="HOST:PORT", help="a Ray cluster to join (--backend ray)")
    sweep.add_argument("--out", metavar="DIR", help="output folder (default: results/sweeps/EXPERIMENT)")
    sweep.add_argument("--quick", action="store_true", help="the experiment's quick variant")
    sweep.add_argument("--quiet", action="store_true", help="no progress line")
    sweep.set_defaults(func=_cmd_sweep)

    view = commands.add_parser("view", help="open a recording in the Rerun viewer (the web viewer without a display)")
    view.add_argument("file", metavar="FILE.rrd")
    view.add_argument("--web", action="store_true", help="serve it in Rerun's web viewer on 127.0.0.1 and print the address")
    view.add_argument("--port", type=int, default=None,
                      help=f"the web viewer's port (default {DEFAULT_WEB_PORT}, or a free one if that is taken)")
    view.set_defaults(func=_cmd_view)

    bench = commands.add_parser("bench", help="bare mj_step against the full twin")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per round (default 10)")
    bench.add_argument("--rounds", type=int, default=3, help="rounds; the figures are medians (default 3)")
    bench.set_defaults(func=_cmd_bench)

    calibrate = commands.add_parser("calibrate", help="refit the model's unknowns and compare every calibration target")
    calibrate.add_argument("--json", action="store_true")
    calibrate.add_argument("--check-only", action="store_true", help="measure the targets with the present parameters")
    calibrate.add_argument("--write", action="store_true",
                           help="write the fitted values into model/fitted.json, the parameter set's fitted values")
    calibrate.add_argument("--jobs", type=int, default=None, metavar="N",
                           help="independent trials at a time (default: the cores)")
    calibrate.add_argument("--quiet", action="store_true")
    calibrate.set_defaults(func=_cmd_calibrate)

    reproduce = commands.add_parser("reproduce", help="the main job: reproduce the thesis into a report")
    reproduce.add_argument("--out", default="results", metavar="DIR", help="output folder (default: results)")
    reproduce.add_argument("--quiet", action="store_true", help="no progress lines")
    reproduce.add_argument("--chapter", type=int, action="append", metavar="N",
                           help="a chapter to reproduce (repeatable; default: all that the twin has: 4, 5, 7, 8)")
    reproduce.add_argument("--quick", action="store_true", help="shortened experiments (for tests)")
    reproduce.add_argument("--full", action="store_true",
                           help="Chapter 8 also as distributions: 16 seeds and a hypercube of the drift's unknowns")
    reproduce.add_argument("--jobs", type=int, default=None, metavar="N",
                           help="runs at a time in separate processes (default: the machine's cores); "
                                "the report is the same for any N")
    reproduce.set_defaults(func=_cmd_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, raise_interrupted) if threading.current_thread() is threading.main_thread() \
        else None
    try:
        return args.func(args)
    except (KeyboardInterrupt, Interrupted) as stop:
        number = stop.signal_number if isinstance(stop, Interrupted) else signal.SIGINT
        where = ""
        if isinstance(stop, Interrupted) and stop.folder is not None:
            where = f" at t = {stop.sim_time_s} s simulated; {stop.folder} is marked interrupted (run.json)"
        print(f"twin: stopped by {signal.Signals(number).name}{where}", file=sys.stderr)
        return 128 + number
    except (UnknownNameError, ParameterError, ValueError) as error:
        print(f"twin: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # output piped into `head` and the like
        return 0
    except (RenderError, ViewerError) as error:
        print(f"twin: error: {error}", file=sys.stderr)
        return 1
    except OSError as error:
        print(f"twin: error: {error}", file=sys.stderr)
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
