"""The examples under examples/ and the README's Python blocks run as a user would run them: in a
fresh interpreter with MUJOCO_GL unset (the model layer chooses the GL backend), short variants
where they take a length."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def as_a_user(*args: str, cwd: Path) -> str:
    """Run ``python ARGS`` in a fresh interpreter without MUJOCO_GL (as a user's shell has it)."""
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    env["PYTHONPATH"] = str(ROOT)
    done = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout


def run_example(name: str, *args: str, cwd: Path) -> str:
    return as_a_user(str(ROOT / "examples" / name), *args, cwd=cwd)


def readme_python_blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", (ROOT / "README.md").read_text(), flags=re.S | re.M)


def test_the_readme_has_the_python_blocks_this_file_runs():
    blocks = readme_python_blocks()
    assert len(blocks) >= 4  # an experiment, reading a recording back, the API, Gymnasium
    assert any("env.render()" in block for block in blocks)


@pytest.mark.parametrize("index", range(len(readme_python_blocks())))
def test_every_python_block_of_the_readme_runs_with_mujoco_gl_unset(tmp_path, index):
    block = readme_python_blocks()[index]
    (tmp_path / "block.py").write_text(block)
    as_a_user("block.py", cwd=tmp_path)


def test_every_example_is_run_here():
    assert {p.name for p in (ROOT / "examples").glob("*.py")} == {"drive_a_square.py", "dm_env_goal.py",
                                                                 "gym_scripted_episode.py", "add_a_sensor.py"}


def test_drive_a_square(tmp_path):
    out = run_example("drive_a_square.py", "--side", "0.3", "--record", "square.rrd", cwd=tmp_path)
    assert out.count("corner") == 4 and "Oe" in out
    assert (tmp_path / "square.rrd").stat().st_size > 10_000


def test_add_a_sensor(tmp_path):
    """The gyro the example adds reads the head's turn, and its recording is written."""
    out = run_example("add_a_sensor.py", "--steps", "40", "--record", "gyro.rrd", cwd=tmp_path)
    found = re.search(r"(\d+) gyro samples .* integrated: ([-\d.]+) degrees, the head turned ([-\d.]+) degrees", out)
    assert found, out
    samples, integrated, turned = int(found[1]), float(found[2]), float(found[3])
    assert samples == 196 and turned == pytest.approx(30.0, abs=1.0) and integrated == pytest.approx(turned, abs=0.3)
    assert (tmp_path / "gyro.rrd").stat().st_size > 10_000


def test_dm_env_goal(tmp_path):
    assert "reached the goal" in run_example("dm_env_goal.py", "--seed", "0", cwd=tmp_path)


@pytest.mark.parametrize("seconds", ["8"])
def test_gym_scripted_episode_is_recorded(tmp_path, seconds):
    out = run_example("gym_scripted_episode.py", "--seconds", seconds, "--out", "episode.rrd", cwd=tmp_path)
    assert "480x360 frame" in out
    assert (tmp_path / "episode.rrd").stat().st_size > 10_000
