"""Run specs, overrides, provenance and sweeps (experiments/spec.py, experiments/sweep.py,
experiments/engine.py): an override reaches the physics; the same specs give the same rows on
the local pool, on a local Ray instance and one by one; a rerun resumes; bad input is a clear
error that writes nothing."""

from __future__ import annotations

import csv
import json

import pyarrow.parquet as pq
import pytest

from cli.main import main
from experiments.engine import EngineError, LocalEngine, RayEngine, make_engine
from experiments.registry import get_experiment
from experiments.runner import CLOCK_FIELDS, comparable_metrics, run_experiment
from experiments.spec import SpecError, check_overrides
from model.params import DEFAULT_PARAMS
from experiments.sweep import (
    SweepError, check_plan, latin_hypercube, parse_ranges, parse_seeds, plan_sweep, range_position, run_spec, run_sweep,
)
from twin.runtime import Twin, TwinConfig

FAST = "step-response"  # quick: three 1.5 s steps, about two seconds a run


def test_an_override_reaches_the_physics(tmp_path):
    """Half the gearbox friction: the case-1 step peaks elsewhere (its overshoot is not monotone
    in the friction, which sets where the loop sticks: at the fit it moves by under a point, its
    peak by tens of ms), the dead band halves and the loop comes to rest elsewhere."""
    half = DEFAULT_PARAMS.drive.gearbox_friction_nm / 2
    committed = run_experiment(FAST, tmp_path / "a", quick=True, rerun=False, progress=False)
    lighter = run_experiment(FAST, tmp_path / "b", quick=True, rerun=False, progress=False,
                             overrides=[f"drive.gearbox_friction_nm={half}"])
    a, b = committed.cases["1"], lighter.cases["1"]
    assert a.overshoot_pct != b.overshoot_pct and abs(a.peak_time_s - b.peak_time_s) > 0.01
    assert b.friction_dead_band_m == pytest.approx(a.friction_dead_band_m / 2, rel=1e-9)
    assert abs(a.final_value_m - b.final_value_m) > 1e-3
    run = json.loads((tmp_path / "b" / "metrics.json").read_text())["run"]
    assert run["overrides"] == {"drive.gearbox_friction_nm": half}
    other = json.loads((tmp_path / "a" / "metrics.json").read_text())["run"]
    assert run["params_sha256"] != other["params_sha256"]


def test_a_configuration_override_reaches_every_twin_the_experiment_makes(tmp_path):
    """floor=carpet on the turn test (whose first runs chose the smooth floor): the smooth runs'
    turns take the carpet's time and the chip sees its grip."""
    smooth = run_experiment("turn-test", tmp_path / "a", quick=True, rerun=False, progress=False)
    carpet = run_experiment("turn-test", tmp_path / "b", quick=True, rerun=False, progress=False,
                            overrides=["floor=carpet"])
    assert carpet.cases["smooth"]["1"] != smooth.cases["smooth"]["1"]
    assert carpet.cases["smooth"]["1"] == carpet.cases["carpet"]["1"]  # every twin on the carpet


def test_an_option_override_changes_the_protocol(tmp_path):
    result = run_experiment("curvature", tmp_path, quick=True, rerun=False, progress=False,
                            overrides=["options.directions=2"])
    assert result.wheel_direction_deg == [0.0, 180.0]


def test_the_run_block_records_where_a_result_came_from(tmp_path):
    run_experiment(FAST, tmp_path, seed=3, quick=True, rerun=False, progress=False)
    run = json.loads((tmp_path / "metrics.json").read_text())["run"]
    assert run["experiment"] == FAST and run["seed"] == 3 and run["quick"] is True and run["overrides"] == {}
    assert set(run["versions"]) >= {"mujoco", "numpy", "numba", "rerun-sdk"}
    assert all(run["versions"][k] for k in ("mujoco", "numpy", "numba", "rerun-sdk"))
    assert len(run["params_sha256"]) == 64 and run["package_version"] and run["git_commit"]
    assert run["started_utc"] <= run["ended_utc"] and run["wall_s"] > 0
    assert set(CLOCK_FIELDS) == {"started_utc", "ended_utc", "wall_s"}
    assert all(k not in comparable_metrics(tmp_path)["run"] for k in CLOCK_FIELDS)


@pytest.mark.parametrize("assignment, message", [
    ("drive.gearbox_frictio=0.1", "unknown parameter path 'drive.gearbox_frictio'"),
    ("drive.gearbox_friction_nm=abc", "drive.gearbox_friction_nm takes a number"),
    ("drive.gearbox_friction_nm=-1", "gearbox_friction_nm: must be zero or positive"),
    ("floor=lava", "floor must be one of smooth, tile, carpet"),
    ("eeruf.period_s=0.01", "too short"),
    ("eeruf.mode=medium", "sonar mode must be 'long' or 'short'"),
    ("seed=4", "the seed is the run's own"),
    ("wings.span_m=1", "unknown parameter path 'wings.span_m'"),
    ("options.nothing=1", "unknown option 'options.nothing'"),
    ("options.record_s=soon", "options.record_s takes a number"),
    ("drive=1", "a parameter is GROUP.FIELD"),
    ("justtext", "an override is PATH=VALUE"),
    # issue 30: every override range-checked before the run, not inside it
    ("drive.gearbox_friction_nm=1e300", "is out of range: an override stays within a factor of 1000"),
    ("simulation.timestep_s=1e-9", "simulation.timestep_s=1e-09 is out of range"),
    ("options.record_s=1e9", "options.record_s=1000000000.0 is out of range"),
    ("options.record_s=-1", "options.record_s must be more than 0, got -1.0"),
    ("options.record_s=0", "options.record_s must be more than 0 (the experiment's own is 3)"),
    ("eeruf.sensors=(0,99)", "EERUFParams.sensors must be distinct sensor numbers 0 to 7"),
    ("eeruf.period_s=1e6", "eeruf.period_s=1000000.0 is out of range"),
])
def test_a_bad_override_is_a_one_line_error_naming_the_path(assignment, message, tmp_path, capsys):
    with pytest.raises(SpecError, match=message.replace("(", r"\(").replace(")", r"\)")):
        check_overrides(get_experiment(FAST), [assignment])
    assert main(["run", FAST, "--quick", "--quiet", "--out", str(tmp_path / "x"), "--set", assignment]) == 2
    err = capsys.readouterr().err
    assert err.startswith("twin: error:") and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x").exists() and not list(tmp_path.iterdir())  # nothing half-written


def test_seeds_and_grids_parse_as_documented():
    assert parse_seeds("0:4") == [0, 1, 2, 3] and parse_seeds("7") == [7] and parse_seeds("1,5") == [1, 5]
    for bad in ("a:b", "3:3", "-1", "1,1"):
        with pytest.raises(SweepError):
            parse_seeds(bad)
    plan = plan_sweep(FAST, [0, 1], {"drive.gearbox_friction_nm": ["0.05", "0.1"], "floor": ["tile", "carpet"]})
    assert len(plan.specs) == 8 and plan.swept == ("drive.gearbox_friction_nm", "floor")
    assert len({s.key for s in plan.specs}) == 8
    sampled = plan_sweep(FAST, [0], ranges={"drive.gearbox_friction_nm": (0.05, 0.15)}, samples=5)
    values = sorted(dict(s.overrides)["drive.gearbox_friction_nm"] for s in sampled.specs)
    assert len(values) == 5 and all(0.05 <= v <= 0.15 for v in values)
    # a Latin hypercube: one sample in each fifth of the range
    assert sorted(int((v - 0.05) / 0.02) for v in values) == [0, 1, 2, 3, 4]


@pytest.fixture(scope="module")
def four_runs(tmp_path_factory):
    """A 4-run sweep (2 seeds x 2 frictions) on the local pool with 2 jobs."""
    out = tmp_path_factory.mktemp("sweep_local")
    plan = check_plan(FAST, [0, 1], {"drive.gearbox_friction_nm": ["0.05", "0.1"]}, quick=True)
    result = run_sweep(plan, out, LocalEngine(2), progress=False)
    return plan, out, result


def _rows(folder):
    with open(folder / "runs.csv") as f:
        return list(csv.DictReader(f))


def test_a_sweep_writes_the_table_the_summary_and_the_plots(four_runs):
    plan, out, result = four_runs
    assert result.ran == 4 and result.failed == 0
    rows = _rows(out)
    assert [r["run"] for r in rows] == [s.key for s in plan.specs] and all(r["status"] == "complete" for r in rows)
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert [t["run"] for t in table] == [r["run"] for r in rows]
    assert table[0]["cases.1.overshoot_pct"] == pytest.approx(float(rows[0]["cases.1.overshoot_pct"]), rel=1e-12)
    by_friction = {float(r["drive.gearbox_friction_nm"]): r for r in rows}
    low, high = by_friction[0.05], by_friction[0.1]  # the physics, through the sweep (the overshoot is not monotone in it)
    assert float(high["cases.1.friction_dead_band_m"]) == pytest.approx(2 * float(low["cases.1.friction_dead_band_m"]))
    assert low["cases.1.overshoot_pct"] != high["cases.1.overshoot_pct"]
    summary = (out / "summary.md").read_text()
    assert "## By drive.gearbox_friction_nm" in summary and "| cases.1.overshoot_pct | 0.05 | 2 |" in summary
    assert (out / "summary.png").stat().st_size > 10_000
    assert (out / "plots" / "cases.1.overshoot_pct.png").stat().st_size > 10_000


def test_the_same_specs_give_the_same_rows_one_by_one(four_runs, tmp_path):
    plan, out, _ = four_runs
    for spec in plan.specs[:2]:
        figures = run_spec(spec, tmp_path / spec.key)
        row = next(r for r in _rows(out) if r["run"] == spec.key)
        assert all(row[k] == str(v) for k, v in figures.items() if v is not None and not isinstance(v, bool))
        assert comparable_metrics(tmp_path / spec.key) == comparable_metrics(out / "runs" / spec.key)


def test_the_same_specs_give_the_same_rows_on_a_local_ray_instance(four_runs, tmp_path):
    plan, out, _ = four_runs
    engine = RayEngine(jobs=2)
    try:
        run_sweep(plan, tmp_path, engine, progress=False)
    finally:
        engine.close()
    assert (tmp_path / "runs.csv").read_bytes() == (out / "runs.csv").read_bytes()
    for spec in plan.specs:
        assert comparable_metrics(tmp_path / "runs" / spec.key) == comparable_metrics(out / "runs" / spec.key)


def test_a_rerun_skips_the_finished_runs(four_runs):
    plan, out, _ = four_runs
    stamps = {s.key: (out / "runs" / s.key / "metrics.json").stat().st_mtime_ns for s in plan.specs}
    again = run_sweep(plan, out, LocalEngine(2), progress=False)
    assert again.skipped == 4 and again.ran == 0
    assert stamps == {s.key: (out / "runs" / s.key / "metrics.json").stat().st_mtime_ns for s in plan.specs}


def test_a_failed_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    """A timestep the chips' period cannot take fails its runs; the others complete."""
    plan = check_plan(FAST, [0], {"simulation.timestep_s": ["0.001024", "0.0015"]}, quick=True)
    result = run_sweep(plan, tmp_path, LocalEngine(2), progress=False)
    rows = {r["simulation.timestep_s"]: r for r in _rows(tmp_path)}
    assert rows["0.001024"]["status"] == "complete"
    assert rows["0.0015"]["status"] == "failed" and "does not divide" in rows["0.0015"]["error"]
    assert result.failed == 1 and "## Failed runs" in (tmp_path / "summary.md").read_text()


def test_bad_sweeps_are_clear_errors_that_write_nothing(tmp_path, capsys):
    out = tmp_path / "sweep"
    cases = [
        (["sweep", "no-such-thing"], "unknown experiment 'no-such-thing'"),
        (["sweep", FAST, "--set", "drive.nothing=1,2"], "unknown parameter path 'drive.nothing'"),
        (["sweep", FAST, "--set", "drive.gearbox_friction_nm=0.1,x"], "takes a number"),
        (["sweep", FAST, "--seeds", "5:2"], "so STOP must be above START, got '5:2'"),
        (["sweep", FAST, "--seeds", "0:0"], "so STOP must be above START, got '0:0'"),
        (["sweep", FAST, "--seeds=-1:3"], "a seed is a whole number of at least 0, got -1 in '-1:3'"),
        (["sweep", FAST, "--seeds", "2,2"], "seed 2 is given twice"),
        (["sweep", FAST, "--sample", "drive.gearbox_friction_nm=0.1:0.2"], "--samples"),
        (["sweep", FAST, "--sample", "drive.gearbox_friction_nm=0.1:0.2", "--samples", "0"],
         "--samples is the number of points of the Latin hypercube, at least 1, got 0"),
        (["sweep", FAST, "--fix", "drive.gearbox_friction_nm=1e300"], "is out of range"),
        (["sweep", FAST, "--backend", "ray", "--address", "127.0.0.1:1"], "cannot reach the Ray cluster at 127.0.0.1:1"),
        (["sweep", FAST, "--address", "127.0.0.1:1"], "goes with --backend ray"),
        (["sweep", FAST, "--jobs", "0"], "at least 1"),
    ]
    for argv, message in cases:
        assert main([*argv, "--out", str(out), "--quiet"]) == 2, argv
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, (argv, err)
        assert not out.exists(), argv


def test_make_engine_names_its_backends():
    assert make_engine("local", 2).name == "local"
    with pytest.raises(ValueError, match="known backends: local, ray"):
        make_engine("slurm", 2)
    with pytest.raises(EngineError, match="HOST:PORT"):
        RayEngine(1, address="nowhere")


def test_the_distributions_section_shows_seeds_and_sensitivities(tmp_path):
    """`twin reproduce --full`'s section, on two quick seeds and a 4-point hypercube of one experiment."""
    from reports.distributions import (PARAMETER_RANGES, distribution_figures, distributions_section,
                                       plan_distributions, run_distributions, runs_record, visit_band_figures)
    from reports.summary import build_distributions

    plans = plan_distributions(seeds=2, samples=4, names=["resync-translation"], quick=True)
    sweeps = run_distributions(tmp_path, jobs=2, plans=plans, progress=False)
    plan, rows, cube, cube_rows = sweeps["resync-translation"]
    assert len(rows) == 2 and len(cube_rows) == 4 and all(r["status"] == "complete" for r in rows + cube_rows)
    assert {p for p in cube.swept} == set(PARAMETER_RANGES)
    bands = visit_band_figures(tmp_path, ["resync-translation"])
    figures = distribution_figures(sweeps, bands)["resync-translation"]
    assert figures["visit_bands"]["with correction"]["runs"] == 2
    assert (tmp_path / "distributions" / "resync-translation" / "visit_bands.png").stat().st_size > 0
    assert figures["seeded_complete"] == 2 and figures["hypercube_complete"] == 4
    error = figures["figures"]["final_true_error_m"]
    values = sorted(r["final_true_error_m"] for r in rows)
    assert error["min"] == values[0] and error["max"] == values[1] and error["median"] == pytest.approx(sum(values) / 2)
    assert error["seed_0"] == next(r["final_true_error_m"] for r in rows if r["seed"] == 0)
    assert error["moved_most_by"] in PARAMETER_RANGES and -1 <= error["rho"] <= 1 and 0 <= error["p"] <= 1
    assert error["significant"] == (error["p"] < 0.05 / len(PARAMETER_RANGES))
    from reports.distributions import collision_figures

    runs = [{"a.collision_visit": None}, {"a.collision_visit": 7}, {"a.collision_visit": 3}]
    assert collision_figures(runs, runs[0]) == {"a.collision_visit": {
        "runs_with": 2, "runs": 3, "seed_0": None, "median": 5.0, "min": 3, "max": 7}}
    cost, commits = runs_record(tmp_path, ["resync-translation"])
    each = [json.loads(p.read_text())["run"] for p in tmp_path.glob("distributions/*/*/runs/*/metrics.json")]
    assert len(each) == 6 and cost == pytest.approx(sum(r["wall_s"] for r in each)) and cost > 0
    assert len(commits) == 1 and commits[0].startswith(each[0]["git_commit"][:10])
    document = build_distributions(distribution_figures(sweeps, bands), jobs=2, runs_wall_s=12.34, runs_commits=commits)
    assert document["run"] == {"seeds": 2, "hypercube_samples": 4, "jobs": 2, "runs": 6, "runs_wall_s": 12.3,
                               "runs_commits": commits}
    assert document["provenance"]["git_commit"] and document["distributions"]["resync-translation"] == figures
    lines = distributions_section(distribution_figures(sweeps, bands))
    assert lines[2].startswith("Each Chapter 8 experiment over 2 seeds at the calibrated parameters, and over 4 points")
    assert "![resync-translation: the error at each visit over seeds](distributions/resync-translation/visit_bands.png)" in lines
    table = [line for line in lines if line.startswith("| final_true_error_m |")]
    assert table and table[0].count("|") == 7 and f"`{error['moved_most_by']}`" in table[0]
    assert f"| {100 * error['median']:.1f} cm |" in table[0]  # the README's words: distances in cm
    assert (tmp_path / "distributions" / "resync-translation" / "seeds" / "summary.md").exists()


def test_a_tuple_parameter_sweeps_in_parentheses():
    from experiments.sweep import parse_grid, split_values

    assert split_values("(0,0,0),(0,0.24,0.48)") == ["(0,0,0)", "(0,0.24,0.48)"]
    assert split_values("0.1,0.2") == ["0.1", "0.2"]
    with pytest.raises(SweepError, match="unbalanced"):
        split_values("(0,0")
    plan = plan_sweep("curvature", [0], parse_grid(["steering.misalignment_deg=(0,0,0),(0,0.24,0.48)"]), quick=True)
    assert [dict(s.overrides)["steering.misalignment_deg"] for s in plan.specs] == [(0.0, 0.0, 0.0), (0.0, 0.24, 0.48)]


def test_a_tuple_range_samples_the_segment_between_its_ends():
    ranges = parse_ranges(["steering.misalignment_deg=(0,0,0):(0,0.24,0.48)", "tyre_friction=0.3:0.9"])
    assert ranges["steering.misalignment_deg"] == ((0.0, 0.0, 0.0), (0.0, 0.24, 0.48))
    points = latin_hypercube(ranges, 6, seed=0)
    fractions = []
    for point in points:
        a = point["steering.misalignment_deg"]
        assert a[0] == 0.0 and a[2] == pytest.approx(2 * a[1], abs=2e-6)  # on the segment
        fractions.append(a[2] / 0.48)
        assert 0.3 <= point["tyre_friction"] <= 0.9
    assert sorted(int(f * 6) for f in fractions) == list(range(6))  # a Latin hypercube: one per stratum
    assert range_position((0.0, 0.1, -0.3)) == 0.3 and range_position("(0, 0.24, 0.48)") == 0.48
    plan = plan_sweep("drift-budget-square", [0], ranges=ranges, samples=2, quick=True)
    first = latin_hypercube(ranges, 2, seed=0)[0]["steering.misalignment_deg"]
    assert dict(plan.specs[0].overrides)["steering.misalignment_deg"] == first


@pytest.mark.parametrize("bad", ["steering.misalignment_deg=(0,0):(0,0.24,0.48)", "tyre_friction=(0.3):0.9",
                                 "steering.misalignment_deg=(0,0,0):(0,0,0)"])
def test_a_bad_tuple_range_is_a_one_line_error(bad):
    with pytest.raises(SweepError, match="--sample"):
        parse_ranges([bad])


def test_the_tyre_friction_override_reaches_the_floors_contacts():
    grippy = Twin(TwinConfig(floor="tile", tyre_friction=0.9))
    floor = grippy.experimenter.truth.model.geom("floor").id
    assert grippy.experimenter.truth.model.geom_friction[floor][0] == pytest.approx(0.9)
    assert Twin(TwinConfig(floor="tile")).experimenter.truth.model.geom_friction[floor][0] == pytest.approx(0.6)
    with pytest.raises(ValueError, match="tyre_friction must be a positive number"):
        TwinConfig(tyre_friction=0.0)


def test_ctrl_c_stops_a_sweep_at_once_and_starts_no_queued_run(tmp_path):
    """Issue 30: after Ctrl-C the pool's queued runs went on. Now the running ones are marked
    interrupted, none starts after the signal, and the command ends within seconds."""
    import datetime
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "sweep"
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONUNBUFFERED="1")
    process = subprocess.Popen([sys.executable, "-m", "cli", "sweep", FAST, "--quick", "--seeds", "0:12", "--jobs",
                                "2", "--quiet", "--out", str(out)], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while not any(not p.parent.name.startswith(".") for p in (out / "runs").glob("*/run.json")):  # one has ended
        assert time.time() < deadline and process.poll() is None, "the sweep never ran"
        time.sleep(0.2)
    signalled = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    process.send_signal(signal.SIGINT)
    start = time.perf_counter()
    _, err = process.communicate(timeout=120)
    stopped_s = time.perf_counter() - start
    assert process.returncode == 130 and "Traceback" not in err, err[-2000:]
    assert err.strip().splitlines()[-1] == "twin: stopped by SIGINT"
    runs = [json.loads(p.read_text()) for p in (out / "runs").glob("*/run.json")]
    assert all(r["status"] in ("complete", "interrupted") for r in runs) and not list((out / "runs").glob(".*")), \
        ([r["status"] for r in runs], list((out / "runs").glob(".*")), err[-2000:])
    late = [r for r in runs if datetime.datetime.fromisoformat(r["started_utc"]) > signalled]
    assert not late and len(runs) < 12, runs
    assert stopped_s < 15.0, stopped_s  # a run stops within a physics step; the workers then end


def test_a_stop_in_a_held_window_waits_for_its_release_even_if_its_handler_was_already_due():
    """A run's folder is made, and a finished run written, with the stops held (experiments/runner.py):
    one that arrives then is blocked at the kernel, and one whose Python handler was already due
    (it arrived a moment before the hold; Python ran it inside the window and left the folder
    "running") finds only a note; at the release the first stop acts as it would have, once."""
    import os
    import signal

    from experiments.runner import HeldStops

    class Stopped(Exception):
        pass

    def stop(number, frame):
        raise Stopped(number)

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        held = HeldStops()
        os.kill(os.getpid(), signal.SIGTERM)  # blocked: nothing happens in the window
        signal.getsignal(signal.SIGTERM)(signal.SIGTERM, None)  # what Python runs for a stop already due
        assert signal.getsignal(signal.SIGTERM) is not stop
        with pytest.raises(Stopped):  # once: the kernel's, delivered at the release, is one more note
            held.release()
        assert signal.getsignal(signal.SIGTERM) is stop
        for _ in range(1000):  # nothing left pending to raise
            pass
        held = HeldStops()
        held.release()  # nothing came: nothing happens
    finally:
        signal.signal(signal.SIGTERM, previous)
