"""The twin runtime: one clock, determinism, numerical safety, odometry, recording, the CLI."""

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.context import ExperimentContext
from experiments.registry import SUITE
from experiments.runner import ExperimentFailed, comparable_metrics, run_experiment
from cli.main import main
from twin.runtime import Twin, TwinConfig, TwinNumericalError
from twin.scheduler import Scheduler
from twin.sensors.eeruf import EERUFParams


def test_scheduler_runs_periodic_events_without_drift_and_in_order():
    s = Scheduler(0.001024)
    seen = []
    s.every(0.002048, lambda t: seen.append(("chip", round(t, 9))), "chip")
    s.at(0.0030, lambda t: seen.append(("once", round(t, 9))), "once")
    s.at(0.0, lambda t: seen.append(("first", t)), "first")
    for _ in range(5000):
        s.run_due()
        s.advance()
    chips = [t for name, t in seen if name == "chip"]
    assert len(chips) == 2500
    assert chips[-1] == pytest.approx(2499 * 0.002048, abs=1e-12)  # k * period, not a sum of steps
    assert seen[0] == ("chip", 0.0) and seen[1] == ("first", 0.0)  # ties in scheduling order
    assert ("once", 0.003) in seen


@pytest.fixture(scope="module")
def square_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("square")
    out = {}
    for label, seed in (("a", 3), ("b", 3), ("c", 4)):
        run_experiment("drive-square", base / label, seed=seed, quick=True, rerun=(label == "a"), progress=False)
        out[label] = base / label
    return out


def test_same_seed_gives_identical_metrics_and_another_seed_differs(square_runs):
    a, b, c = (comparable_metrics(square_runs[k]) for k in "abc")
    assert a == b  # every figure and the provenance, the clocks left out
    assert a != c
    assert {k: v for k, v in a.items() if k != "run"} != {k: v for k, v in c.items() if k != "run"}


def test_odometry_tracks_ground_truth_and_its_error_is_not_random(square_runs):
    a = json.loads((square_runs["a"] / "metrics.json").read_text())
    c = json.loads((square_runs["c"] / "metrics.json").read_text())
    assert a["odometry_error_m"] < 0.02 * 4 * a["side_m"]  # under 2% of the path
    for corner in a["corners"]:
        assert np.hypot(*np.subtract(corner["truth_m"], corner["odometry_m"])) < 0.02
    # The seed moves only the sensors' noise: the drive, its slip and so the odometry are the same.
    assert a["corners"] == c["corners"]
    assert a["sonar_readings"] > 0 and a["magnetometer_counts"] != c["magnetometer_counts"]


def test_recording_holds_the_robot_the_sonar_and_the_chip_signals(square_runs):
    rrd = square_runs["a"] / "recording.rrd"
    assert rrd.stat().st_size > 10_000
    viewer = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    printed = subprocess.run([viewer, "rrd", "print", str(rrd)], capture_output=True, text=True, timeout=120)
    assert printed.returncode == 0, printed.stderr
    text = printed.stdout + printed.stderr
    for entity in ("/world/robot/visual_geometries/chassis", "/world/robot/visual_geometries/head",
                   "/world/robot/joints/root", "/world/robot/joints/head", "/world/arena/wall_north",
                   "/world/robot/head/sonar/1", "/world/paths/truth", "/world/robot/head/magnetometer",
                   "/signals/drive/command",
                   "/signals/steering/position", "/signals/magnetometer/A"):
        assert entity in text, entity
    detailed = subprocess.run([viewer, "rrd", "print", "-vv", str(rrd)], capture_output=True, text=True, timeout=120)
    assert "index_name: sim_time" in detailed.stdout  # the simulated-time timeline
    import re

    rows = [int(n) for n in re.findall(r"with (\d+) rows .* - /signals/drive/command - data columns: \[Scalars", text)]
    assert sum(rows) > 100  # the drive chip's command over the whole run


def test_recording_never_changes_the_results(square_runs):
    a = comparable_metrics(square_runs["a"])  # recorded
    b = comparable_metrics(square_runs["b"])  # not recorded, same seed
    assert a == b


def test_a_numerical_failure_stops_with_the_time_and_the_cause():
    twin = Twin(TwinConfig())
    twin._model.opt.timestep = 0.5  # far too long a step for this mechanism
    with pytest.raises(TwinNumericalError, match=r"MuJoCo warning mjWARN_\w+ at t = \d+\.\d+ s"):
        twin.run_for(20.0)


def test_a_twin_made_through_the_context_carries_the_runs_seed_unless_the_experiment_gives_one(tmp_path):
    context = ExperimentContext(tmp_path, seed=7, rerun=False, progress=False)
    sonar_draw = lambda twin: twin._sonar.rng.bit_generator.state  # noqa: E731 (the seed's use: the sonar's jitter)
    run_seeded = context.make_twin(TwinConfig(), "run")
    assert run_seeded.config.seed == 7
    assert sonar_draw(run_seeded) == sonar_draw(Twin(TwinConfig(seed=7))) != sonar_draw(Twin(TwinConfig()))
    assert context.make_twin(TwinConfig(seed=2), "own").config.seed == 2
    assert context.configure(TwinConfig(seed=0)).seed == 0  # an explicit 0 is the experiment's, not the default
    assert Twin(TwinConfig()).config.seed == 0  # made directly: seed 0


def test_a_failed_experiment_keeps_its_partial_outputs(tmp_path, monkeypatch):
    def explode(context, **options):
        twin = context.make_twin(TwinConfig(), "boom")
        twin._model.opt.timestep = 0.5
        twin.run_for(20.0)

    square = SUITE["drive-square"]
    monkeypatch.setitem(SUITE._experiments, "drive-square", dataclasses.replace(square, run_function=explode))
    with pytest.raises(ExperimentFailed, match="partial outputs kept"):
        run_experiment("drive-square", tmp_path, rerun=True, progress=False)
    error = json.loads((tmp_path / "error.json").read_text())
    assert "MuJoCo warning" in error["error"]
    assert (tmp_path / "recording.rrd").exists()
    run = json.loads((tmp_path / "run.json").read_text())  # marked: it does not look finished
    assert run["status"] == "failed" and "MuJoCo warning" in run["error"] and run["sim_time_s"] > 0
    assert not (tmp_path / "metrics.json").exists()


def moving_rejection(compensate: bool, seconds: float = 4.0) -> float:
    """Drive towards the rectangle's east wall at about 0.2 m/s; the fraction of judged
    readings rejected."""
    twin = Twin(TwinConfig(arena="rectangle", start_pose=(-0.7, 0.0, 0.0),
                           eeruf=EERUFParams(period_s=0.2, compensate_velocity=compensate)))
    rounds = []
    twin.hardware.sensing.rounds.subscribe(rounds.append)
    twin.hardware.drive.set_integral_velocity(4, acceleration_reg=32)  # 4 counts/sample = 0.18 m/s
    twin.run_for(1.0)
    twin.hardware.sensing.start(None)
    twin.run_for(seconds)
    judged = [v for r in rounds[2:] for v, x in zip(r.valid, r.ranges_m) if x is not None]
    assert len(judged) > 50
    return 1.0 - float(np.mean(judged))


def test_velocity_compensation_cuts_the_rejection_rate_of_a_moving_robot():
    without, with_compensation = moving_rejection(False), moving_rejection(True)
    # §7.3: compensation "cut the rejection rate substantially". What remains comes from oblique
    # walls, whose nearest point in the beam does not move as the axis does.
    assert with_compensation < 0.8 * without, (without, with_compensation)


def test_cli_lists_runs_and_refuses_an_unknown_experiment(tmp_path, capsys):
    assert main(["list"]) == 0
    assert "drive-square" in capsys.readouterr().out
    assert main(["run", "no-such-thing"]) == 2
    err = capsys.readouterr().err
    assert "known experiments:" in err and "drive-square" in err and "step-response" in err
    assert main(["run", "drive-square", "--quick", "--no-rerun", "--quiet", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "metrics.json").exists() and (tmp_path / "paths.png").exists()
    assert not (tmp_path / "recording.rrd").exists()


def test_bench_reports_the_promised_keys(capsys):
    assert main(["bench", "--json", "--seconds", "0.3", "--rounds", "1"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("real_time_factor", "overhead_ratio", "recording_ratio", "mj_step_us", "twin_step_us",
                "recorded_step_us"):
        assert result[key] > 0
    # the ratios are those of the costs measured (a timing's size is the benchmark's business, not a test's)
    assert result["overhead_ratio"] == pytest.approx(result["twin_step_us"] / result["mj_step_us"], rel=1e-9)
    assert result["recording_ratio"] == pytest.approx(result["recorded_step_us"] / result["twin_step_us"], rel=1e-9)
    assert result["real_time_factor"] == pytest.approx(result["timestep_s"] * 1e6 / result["twin_step_us"], rel=1e-3)
    assert result["rounds"] == 1 and result["timestep_s"] == pytest.approx(0.001024) and result["sonar_firings"] > 0


def test_host_never_reads_ground_truth():
    """The host's inputs are the chips, the collision register, the head register and the sonar
    readings: it holds no reference to the physics."""
    twin = Twin(TwinConfig())
    host_refs = vars(twin._host).values()
    assert not any(ref is twin._data or ref is twin._model or ref is twin.experimenter.truth for ref in host_refs)
    import inspect

    import twin.host as host_module

    source = inspect.getsource(host_module)
    assert "mujoco" not in source and "truth" not in source.replace("ground truth", "")
