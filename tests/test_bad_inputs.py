"""Bad inputs get a clear error naming what was wrong, never a traceback or silent garbage
(issue 18): a table of Python API calls with the exception and message each must raise, and of
command lines with their exit code and message."""

import math
import os
import subprocess
import sys

import pytest

from controllers.hctl1100 import ChipError, HCTL1100, Reg
from controllers.host_api import MotionController
from controllers.motors import HBridge
from controllers.stepper import StepperMotor
from model.params import DEFAULT_PARAMS
from navigation.topomap import TopoMap
from cli.main import main
from twin.runtime import Twin, TwinConfig
from twin.sensors.eeruf import EERUFParams
from twin.sensors.magnetometer import MagnetometerParams


def _drive() -> MotionController:
    host = MotionController(HCTL1100("drive"))
    host.initialise("2")
    return host


def _map() -> TopoMap:
    return TopoMap(delta_m=0.4)


EIGHT = [1.0] * 8
API = [
    ("magnetometer window NaN", lambda: MagnetometerParams(window_s=math.nan), ValueError,
     "MagnetometerParams.window_s must be a positive number"),
    ("magnetometer window negative", lambda: MagnetometerParams(window_s=-0.04), ValueError,
     "MagnetometerParams.window_s"),
    ("EERUF period NaN", lambda: EERUFParams(period_s=math.nan), ValueError, "EERUFParams.period_s"),
    ("EERUF threshold infinite", lambda: EERUFParams(rejection_threshold_m=math.inf), ValueError,
     "EERUFParams.rejection_threshold_m"),
    ("H-bridge duty NaN", lambda: HBridge().mean_current(math.nan, 0.0, 24.0), ValueError, "PWM duty must be a finite"),
    ("stepper duty NaN", lambda: StepperMotor(DEFAULT_PARAMS.stepper).torque_from_phases(3, math.nan, 0.0, 0.0, 1e-3),
     ValueError, "PWM duty must be a finite"),
    ("chip register float", lambda: HCTL1100("drive").write(Reg.FILTER_GAIN_K, 3.5), ChipError,
     "R22H takes an integer byte"),
    ("chip register bool", lambda: HCTL1100("drive").write(Reg.FILTER_GAIN_K, True), ChipError,
     "R22H takes an integer byte"),
    ("chip register number float", lambda: HCTL1100("drive").read(34.0), ChipError, "no register 34.0"),
    ("chip encoder count float", lambda: HCTL1100("drive").sample(1.5), ChipError, "the encoder count is an integer"),
    ("trapezoid velocity float", lambda: _drive().trapezoidal_move(1000, 1, 5.5), ChipError,
     "max_velocity_reg must be a whole number"),
    ("trapezoid final float", lambda: _drive().trapezoidal_move(1000.5, 1, 5), ChipError,
     "final_counts must be a whole number"),
    ("integral velocity float", lambda: _drive().set_integral_velocity(2.5, 16), ChipError,
     "counts_per_sample must be a whole number"),
    ("proportional velocity NaN", lambda: _drive().set_proportional_velocity(math.nan), ChipError,
     "command velocity must be a finite number"),
    ("position float", lambda: _drive().move_to(1.5), ChipError, "a position must be a whole number"),
    ("position too large", lambda: _drive().move_to(1 << 24), ChipError, "does not fit the chip's 24-bit"),
    ("map position NaN", lambda: _map().update(math.nan, 0.0, EIGHT), ValueError, "TopoMap.update: x must be a finite"),
    ("map range infinite", lambda: _map().update(0.0, 0.0, [math.inf] + EIGHT[1:]), ValueError,
     "range 0 must be a finite number of metres"),
    ("map range negative", lambda: _map().update(0.0, 0.0, EIGHT[:7] + [-0.5]), ValueError,
     "range 7 must be a finite number of metres, at least 0"),
    ("map field NaN", lambda: _map().update(0.0, 0.0, EIGHT, [math.nan, 0.0]), ValueError,
     "field component 0 must be a finite number"),
    # issue 30: a node made by hand, and the start, took NaN and inf
    ("map node NaN", lambda: _map().add_node(math.nan, 0.0, EIGHT), ValueError, "TopoMap.add_node: x must be a finite"),
    ("map node range infinite", lambda: _map().add_node(0.0, 0.0, [math.inf] + EIGHT[1:]), ValueError,
     "TopoMap.add_node: range 0 must be a finite number"),
    ("map start infinite", lambda: _map().start(0.0, math.inf, EIGHT), ValueError, "TopoMap.start: y must be a finite"),
    ("map start range NaN", lambda: _map().start(0.0, 0.0, EIGHT[:7] + [math.nan]), ValueError,
     "TopoMap.start: range 7 must be a finite number"),
]


@pytest.mark.parametrize("label, call, error, message", API, ids=[row[0] for row in API])
def test_the_python_api_refuses_bad_input_with_a_message(label, call, error, message):
    with pytest.raises(error, match=message):
        call()


@pytest.fixture(scope="module")
def twin():
    return Twin()


@pytest.mark.parametrize("call, message", [
    (lambda t: t.robot.reset_odometry(math.nan), "reset_odometry's x_m must be a finite number"),
    (lambda t: t.robot.reset_odometry(0.0, 0.0, math.inf), "reset_odometry's theta_rad must be a finite number"),
    (lambda t: t.run_for(math.nan), "run_for's seconds must be a finite, non-negative number"),
    (lambda t: t.run_until(lambda: False, 1.0, poll_s=0.0), "poll_s must be a positive number"),
    (lambda t: t.step_head(1, rate_steps_per_s=-3.0), "rate must be a positive number"),
])
def test_the_twin_refuses_bad_input_before_it_runs(twin, call, message):
    before = twin.time_s
    with pytest.raises(ValueError, match=message):
        call(twin)
    assert twin.time_s == before


CLI = [
    (["render", "--out", "frame"], 2, "--out must name a .png file"),
    (["render", "--out", "frame.png", "--width", "-5"], 2, "image width must be a whole number of pixels"),
    (["bench", "--seconds", "0"], 2, "--seconds must be a number of simulated seconds in (0, 600]"),
    (["bench", "--seconds", "nan"], 2, "--seconds must be"),
    (["bench", "--seconds", "1e9"], 2, "--seconds must be"),
    (["bench", "--rounds", "0"], 2, "--rounds must be a whole number from 1 to 100"),
    (["reproduce", "--jobs", "0"], 2, "--jobs must be at least 1"),
]


@pytest.mark.parametrize("argv, code, message", CLI, ids=[" ".join(row[0]) for row in CLI])
def test_the_command_line_refuses_bad_input_with_one_line(argv, code, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == code
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_an_unknown_rendering_backend_stops_only_rendering(tmp_path):
    env = dict(os.environ, MUJOCO_GL="bogus")
    run = lambda *argv: subprocess.run([sys.executable, "-m", "cli", *argv], env=env, cwd=tmp_path,  # noqa: E731
                                       capture_output=True, text=True, timeout=120)
    assert run("--help").returncode == 0
    listing = run("list")
    assert listing.returncode == 0 and "step-response" in listing.stdout
    render = run("render", "--out", str(tmp_path / "x.png"))
    assert render.returncode == 1 and "Traceback" not in render.stderr
    assert "MUJOCO_GL='bogus' is not a rendering backend" in render.stderr


def test_the_host_keeps_a_bounded_number_of_rounds():
    from twin.host import KEPT_ROUNDS

    twin = Twin()
    assert twin._host.rounds.maxlen == KEPT_ROUNDS
    for k in range(KEPT_ROUNDS + 5):
        twin._host.on_round(type("Round", (), {"time_s": float(k), "ranges_m": [None] * 8, "valid": [False] * 8})())
    assert len(twin._host.rounds) == KEPT_ROUNDS and twin._host.rounds[0].time_s == 5.0


def test_the_configuration_switches_the_hosts_memory_of_rounds_off():
    kept = {}
    for keep in (True, False):
        twin = Twin(TwinConfig(keep_rounds=keep))
        twin.hardware.sensing.start(None)
        twin.run_for(1.0)
        kept[keep] = len(twin._host.rounds)
    assert kept[True] >= 3 and kept[False] == 0


def test_a_start_pose_outside_the_arena_is_refused():
    from twin.runtime import TwinConfig

    with pytest.raises(ValueError, match="start_pose \\(5.0, 0.0\\) is outside the arena 'rectangle'"):
        Twin(TwinConfig(arena="rectangle", start_pose=(5.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="start_pose must be finite numbers"):
        Twin(TwinConfig(arena="rectangle", start_pose=(0.0, math.nan, 0.0)))


def test_model_export_with_a_bad_floor_writes_nothing(tmp_path, capsys):
    out = tmp_path / "model"
    assert main(["model", "export", "--out", str(out), "--floor", "ice"]) == 2
    assert "unknown floor type 'ice'" in capsys.readouterr().err and not out.exists()


def test_mujoco_warnings_go_to_stderr_and_leave_no_log_file_in_the_working_folder(tmp_path):
    script = ("from twin.runtime import Twin, TwinConfig, TwinNumericalError\n"
              "t = Twin(TwinConfig()); t._model.opt.timestep = 0.5\n"
              "try:\n    t.run_for(20.0)\nexcept TwinNumericalError:\n    pass\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, MUJOCO_GL="egl", PYTHONPATH=os.getcwd()))
    assert done.returncode == 0, done.stderr
    assert "MuJoCo: Nan, Inf or huge value" in done.stderr and not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("backend", ["osmesa", "glfw"])
def test_a_rendering_backend_that_cannot_start_here_is_one_line(tmp_path, backend):
    env = dict(os.environ, MUJOCO_GL=backend, DISPLAY="")
    done = subprocess.run([sys.executable, "-m", "cli", "render", "--out", str(tmp_path / "x.png")], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    if done.returncode == 0:  # the backend works on this machine
        assert (tmp_path / "x.png").stat().st_size > 1000
    else:
        assert done.returncode == 1 and "Traceback" not in done.stderr
        assert done.stderr.strip().splitlines() == [done.stderr.strip()]
        assert f"off-screen rendering failed with MUJOCO_GL='{backend}'" in done.stderr
