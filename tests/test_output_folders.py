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


# issue 30: what --out and --force may replace, each case a row: the command line, its exit code
# and one line of message, and nothing of what was there lost

ROOT = Path(__file__).resolve().parent.parent
QUICK = ["--quick", "--quiet", "--no-rerun"]


@pytest.fixture
def source_tree(tmp_path, monkeypatch):
    """A stand-in for the source tree (pyproject.toml, a committed results/summary.json), the
    working directory: a broken check then damages a copy, never the repository's results."""
    import experiments.output

    tree = tmp_path / "tree"
    (tree / "results").mkdir(parents=True)
    (tree / "pyproject.toml").write_text("[project]\n")
    (tree / "results" / "summary.json").write_text('{"committed": true}\n')
    monkeypatch.setattr(experiments.output, "SOURCE_TREE", tree)
    monkeypatch.chdir(tree)
    return tree


@pytest.mark.parametrize("argv, message", [
    (["reproduce", "--quick", "--chapter", "7"], "results is the source tree's committed results/"),
    (["run", "magnetometer", *QUICK, "--out", "results"], "results is the source tree's committed results/"),
    (["run", "magnetometer", *QUICK, "--out", "results", "--force"], "committed results/"),
    (["run", "magnetometer", *QUICK, "--out", "..", "--force"], "holds the working directory"),
    (["sweep", "magnetometer", "--quick", "--seeds", "0", "--out", "results"], "committed results/"),
])
def test_no_command_writes_into_the_committed_results(argv, message, capsys, source_tree):
    code, err = _run(argv, capsys)
    assert code == 2 and message in err and len(err.splitlines()) == 1, err
    assert [p.name for p in (source_tree / "results").iterdir()] == ["summary.json"]
    assert (source_tree / "results" / "summary.json").read_text() == '{"committed": true}\n'


def test_update_committed_is_what_lets_the_main_job_rewrite_results():
    from experiments.output import OutputFolderError, check_not_committed, committed_results

    assert committed_results() == ROOT / "results"  # the repository's own, found from the package
    check_not_committed(ROOT / "results", update_committed=True)  # scripts/reproduce.sh passes it
    with pytest.raises(OutputFolderError, match="or add --update-committed"):
        check_not_committed(ROOT / "results", update_committed=False)
    with pytest.raises(OutputFolderError, match="holds the source tree's committed results/"):
        check_not_committed(ROOT, update_committed=True)
    assert "--update-committed" in (ROOT / "scripts" / "reproduce.sh").read_text()


def test_force_never_replaces_the_working_directory_or_files_no_run_wrote(tmp_path, capsys, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    (work / "mine.txt").write_text("a user's file")
    monkeypatch.chdir(work)
    for out in (".", str(work), str(tmp_path)):
        code, err = _run(["run", "magnetometer", *QUICK, "--out", out, "--force"], capsys)
        assert code == 2 and "holds the working directory, which a run never replaces" in err, err
    assert (work / "mine.txt").read_text() == "a user's file"
    out = tmp_path / "out"
    assert _run(["run", "magnetometer", *QUICK, "--out", str(out)], capsys)[0] == 0
    assert json.loads((out / "run.json").read_text())["files"] == ["magnetometer.png", "metrics.json"]
    (out / "notes.txt").write_text("mine")
    code, err = _run(["run", "sonar-accuracy", *QUICK, "--out", str(out), "--force"], capsys)
    assert code == 2 and "holds files that no run wrote (notes.txt)" in err, err
    assert (out / "notes.txt").read_text() == "mine" and (out / "metrics.json").exists()


def test_a_failed_run_keeps_the_complete_run_it_would_have_replaced(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(["run", "step-response", *QUICK, "--out", str(out)], capsys)[0] == 0
    complete = (out / "metrics.json").read_bytes()
    code, err = _run(["run", "step-response", *QUICK, "--out", str(out), "--set", "simulation.timestep_s=0.0015"],
                     capsys)
    assert code == 1 and f"partial outputs kept in {out}.failed" in err, err
    assert (out / "metrics.json").read_bytes() == complete
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert json.loads((tmp_path / "out.failed" / "run.json").read_text())["status"] == "failed"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "out.failed"]


def test_a_read_only_folder_a_damaged_run_json_and_a_busy_folder_are_refused(tmp_path, capsys):
    from experiments.output import FolderLock

    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    code, err = _run(["run", "magnetometer", *QUICK, "--out", str(locked)], capsys)
    assert code == 2 and f"{locked} is read-only" in err and locked.stat().st_mode & 0o777 == 0o500
    for text, message in (("{not json", "run.json cannot be read (JSONDecodeError)"),
                          ('{"status": "complete"}', "run.json does not name the experiment that wrote it")):
        damaged = tmp_path / f"damaged{len(text)}"
        damaged.mkdir()
        (damaged / "run.json").write_text(text)
        code, err = _run(["run", "magnetometer", *QUICK, "--out", str(damaged), "--force"], capsys)
        assert code == 2 and message in err and "None" not in err, err
        assert (damaged / "run.json").read_text() == text
    busy = tmp_path / "busy"
    with FolderLock(busy):
        code, err = _run(["run", "magnetometer", *QUICK, "--out", str(busy)], capsys)
        assert code == 2 and f"another run (process {os.getpid()}) is writing into {busy}" in err, err
        code, err = _run(["sweep", "magnetometer", "--quick", "--quiet", "--seeds", "0", "--out", str(busy)], capsys)
        assert code == 2 and "is writing into" in err, err
    assert not busy.exists() and not (tmp_path / ".busy.lock").exists()


def test_a_killed_runs_staging_folder_is_removed_by_the_next_run(tmp_path, capsys):
    out = tmp_path / "out"
    stale = tmp_path / ".out.staging-999999"
    stale.mkdir()
    (stale / "run.json").write_text(json.dumps({"experiment": "magnetometer", "status": "running"}))
    (stale / "recording.rrd").write_bytes(b"half")
    code, err = _run(["run", "magnetometer", *QUICK, "--out", str(out)], capsys)
    assert code == 0 and f"removed {stale}, left by a run that was killed" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_two_runs_into_one_folder_at_once_the_second_is_refused(tmp_path):
    out = tmp_path / "out"
    env = dict(os.environ, MUJOCO_GL="egl")
    argv = [sys.executable, "-m", "cli", "run", "behaviour-mapping-rect", "--quiet", "--no-rerun", "--out", str(out)]
    first = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        while not (tmp_path / ".out.lock").exists():
            assert time.time() < deadline and first.poll() is None, first.communicate()
            time.sleep(0.1)
        second = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300)
        assert first.poll() is None  # still running: the two overlapped
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=120)
    assert second.returncode == 2 and "Traceback" not in second.stderr
    assert second.stderr.strip() == f"twin: error: another run (process {first.pid}) is writing into {out}; wait " \
        "for it to end or choose another folder"
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"  # the first run's, whole
