"""Output folders as transactions, and runs that stop cleanly (issue 18): no folder mixes two
runs or looks finished when it is not; a lost recording costs the recording only; SIGINT and
SIGTERM finalise the recording and mark the folder."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cli.main import main


def _run(argv, capsys):
    code = main(argv)
    return code, capsys.readouterr().err.strip()


def test_a_folder_holding_another_experiments_results_is_refused_and_force_replaces_it(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(["run", "magnetometer", "--quick", "--quiet", "--no-rerun", "--out", str(out)], capsys)[0] == 0
    run = json.loads((out / "run.json").read_text())
    assert run["experiment"] == "magnetometer" and run["status"] == "complete" and run["seed"] == 0
    before = sorted(p.name for p in out.iterdir())
    code, err = _run(["run", "sonar-accuracy", "--quick", "--quiet", "--no-rerun", "--out", str(out)], capsys)
    assert code == 2 and "holds the results of 'magnetometer', not 'sonar-accuracy'" in err and "--force" in err
    assert sorted(p.name for p in out.iterdir()) == before  # untouched
    code, _ = _run(["run", "sonar-accuracy", "--quick", "--quiet", "--no-rerun", "--force", "--out", str(out)], capsys)
    assert code == 0 and json.loads((out / "run.json").read_text())["experiment"] == "sonar-accuracy"
    assert not (out / "magnetometer.png").exists()  # replaced whole, nothing of the old run left
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging folder left behind


def test_unknown_files_an_empty_name_a_bad_seed_and_an_unwritable_place_are_refused_first(tmp_path, capsys):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    code, err = _run(["run", "magnetometer", "--quick", "--out", str(foreign)], capsys)
    assert code == 2 and "holds files that no run wrote" in err
    code, err = _run(["run", "magnetometer", "--quick", "--out", ""], capsys)
    assert code == 2 and "--out must name a folder" in err
    with pytest.raises(SystemExit) as exit_:
        main(["run", "magnetometer", "--seed", "-1", "--out", str(tmp_path / "s")])
    assert exit_.value.code == 2 and "the seed must be a whole number, at least 0, got '-1'" in capsys.readouterr().err
    code, err = _run(["run", "magnetometer", "--quick", "--out", str(foreign / "notes.txt" / "run")], capsys)
    assert code == 2 and "cannot write into" in err and str(foreign / "notes.txt") in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["foreign"]


def test_a_recording_that_cannot_be_written_costs_only_the_recording(tmp_path, capsys, monkeypatch):
    import twin.recording

    def full_disk(self):
        raise RuntimeError("File too large: recording.rrd")

    monkeypatch.setattr(twin.recording.Recorder, "close", full_disk)
    out = tmp_path / "out"
    code, err = _run(["run", "drive-square", "--quick", "--quiet", "--out", str(out)], capsys)
    assert code == 3 and "the recording could not be written (failed: File too large: recording.rrd)" in err
    assert json.loads((out / "metrics.json").read_text())["sim_time_s"] > 0
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "complete" and run["recording"].startswith("failed: File too large")


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_a_run_cleanly(tmp_path, sig, code):
    out = tmp_path / "out"
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONUNBUFFERED="1")
    process = subprocess.Popen([sys.executable, "-m", "cli", "run", "behaviour-mapping-rect", "--out", str(out)],
                               cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not any(p.name.startswith(".out.staging") and (p / "recording.rrd").exists() for p in tmp_path.iterdir()):
        assert time.time() < deadline and process.poll() is None, "the run never started"
        time.sleep(0.2)
    time.sleep(3.0)  # well into the simulation
    process.send_signal(sig)
    _, err = process.communicate(timeout=120)
    assert process.returncode == code
    lines = err.strip().splitlines()
    assert "Traceback" not in err and lines[-1].startswith(f"twin: stopped by {signal.Signals(sig).name} at t = ")
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "interrupted" and run["signal"] == signal.Signals(sig).name and run["sim_time_s"] > 0
    assert not (out / "metrics.json").exists()
    viewer = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    verify = subprocess.run([viewer, "rrd", "verify", str(out / "recording.rrd")], capture_output=True, text=True,
                            timeout=120)
    assert verify.returncode == 0, verify.stderr
