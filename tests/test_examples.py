"""The examples under examples/ run as a user would run them (short variants where they take a length)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def run_example(name: str, *args: str, cwd: Path) -> str:
    env = dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, str(ROOT / "examples" / name), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_every_example_is_run_here():
    assert {p.name for p in (ROOT / "examples").glob("*.py")} == {"drive_a_square.py", "dm_env_goal.py",
                                                                 "gym_scripted_episode.py"}


def test_drive_a_square(tmp_path):
    out = run_example("drive_a_square.py", "--side", "0.3", "--record", "square.rrd", cwd=tmp_path)
    assert out.count("corner") == 4 and "Oe" in out
    assert (tmp_path / "square.rrd").stat().st_size > 10_000


def test_dm_env_goal(tmp_path):
    assert "reached the goal" in run_example("dm_env_goal.py", "--seed", "0", cwd=tmp_path)


@pytest.mark.parametrize("seconds", ["8"])
def test_gym_scripted_episode_is_recorded(tmp_path, seconds):
    out = run_example("gym_scripted_episode.py", "--seconds", seconds, "--out", "episode.rrd", cwd=tmp_path)
    assert "480x360 frame" in out
    assert (tmp_path / "episode.rrd").stat().st_size > 10_000
