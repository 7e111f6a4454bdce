"""The `twin` command line: model info, export, render and user errors."""

import json
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
import yourdfpy

from cli.main import main
from model.arenas import ARENAS
from model.scene import load_scene


def run_twin(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cli", *args], capture_output=True, text=True, timeout=300)


def test_model_info_json_has_the_promised_keys(capsys):
    assert main(["model", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    for key in ("total_mass_kg", "bodies", "joints", "actuators", "sensors"):
        assert key in info
    assert info["total_mass_kg"] == pytest.approx(5.0, rel=0.01)
    assert {"drive_motor", "steer_motor", "head_motor"} <= set(info["actuators"])
    assert {"odometry_encoder", "steer_encoder", "magnetometer"} <= set(info["sensors"])


def test_model_info_table_is_human_readable(capsys):
    assert main(["model", "info", "--arena", "rectangle", "--floor", "carpet"]) == 0
    out = capsys.readouterr().out
    assert "total mass" in out and "5.000 kg" in out and "arena rectangle, floor carpet" in out


def test_unknown_arena_is_a_clear_error_with_exit_code_2():
    result = run_twin("render", "--out", "never.png", "--arena", "kitchen")
    assert result.returncode == 2
    assert "unknown arena 'kitchen'" in result.stderr
    assert "open, rectangle, rectangle-circle" in result.stderr
    assert "Traceback" not in result.stderr


def test_missing_subcommand_is_a_usage_error():
    result = run_twin("model")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr


def test_twin_alone_lists_what_it_can_do(capsys):
    """`twin` with no command prints its help (the commands and what each does), not an error."""
    from cli.main import COMMANDS, main

    assert main([]) == 0
    out = capsys.readouterr().out
    words = " ".join(out.split())  # argparse wraps the summaries
    assert out.startswith("usage: twin") and all(f" {name} {' '.join(summary.split())}" in words
                                                   for name, summary in COMMANDS.items())


def test_export_writes_loadable_mjcf_scenes_and_urdf(tmp_path, capsys):
    assert main(["model", "export", "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"robot.xml", "scene.xml", "scene_rectangle.xml", "scene_rectangle_circle.xml", "robot.urdf"} <= names
    from model.scene import PATCH_TYRES, load_scene, standalone_params

    reference = load_scene("rectangle", "tile", standalone_params(load_scene("open").params)).model
    exported = mujoco.MjModel.from_xml_path(str(tmp_path / "scene_rectangle.xml"))
    # bare MuJoCo runs no contact patches: the twin's scene has their load sensors, the file not
    assert load_scene("rectangle", "tile").model.nsensor == exported.nsensor + len(PATCH_TYRES)
    assert (exported.nbody, exported.njnt, exported.neq, exported.ntendon, exported.nu, exported.nsensor) == (
        reference.nbody, reference.njnt, reference.neq, reference.ntendon, reference.nu, reference.nsensor)
    assert exported.body_mass.sum() == pytest.approx(reference.body_mass.sum())
    home, reference_home = exported.key("home").qpos, reference.key("home").qpos
    np.testing.assert_allclose(home[7:], reference_home[7:])  # the wheels' misalignment as the twin's
    np.testing.assert_allclose(home[:7], [0, 0, 0, 1, 0, 0, 0])  # the file's world is the start frame
    text = (tmp_path / "scene_rectangle.xml").read_text()
    assert '<include file="robot.xml"/>' in text and 'name="chassis"' not in text  # Menagerie's layout
    np.testing.assert_allclose(exported.dof_frictionloss, reference.dof_frictionloss, rtol=1e-5)  # MJCF prints 6 digits
    robot = mujoco.MjModel.from_xml_path(str(tmp_path / "robot.xml"))
    assert robot.body_mass.sum() == pytest.approx(5.0)
    from dm_control import mujoco as dm_mujoco  # the files load the way dm_control's tasks load theirs

    physics = dm_mujoco.Physics.from_xml_path(str(tmp_path / "scene_rectangle.xml"))
    physics.step()
    assert physics.named.data.qpos["root"].shape == (7,) and np.isfinite(physics.data.qpos).all()
    urdf = yourdfpy.URDF.load(str(tmp_path / "robot.urdf"), load_meshes=False)
    assert "chassis" in urdf.link_map


def halton_controls(model: mujoco.MjModel, data: mujoco.MjData, i: int) -> None:
    """MuJoCo Menagerie's test/model_test.py: controls across each range from a Halton sequence."""
    for j in range(model.nu):
        low, high = model.actuator_ctrlrange[j] if model.actuator_ctrllimited[j] else (-1.0, 1.0)
        data.ctrl[j] = 0.5 * (low + high) + 0.5 * (high - low) * (2 * mujoco.mju_Halton(i, j + 2) - 1)


def test_every_exported_file_steps_a_second_from_its_default_pose_without_warnings(tmp_path):
    """Menagerie's model test as it stands: MjData made from the file (no keyframe), a second of
    pseudorandom controls, no MuJoCo warning."""
    assert main(["model", "export", "--out", str(tmp_path)]) == 0
    files = sorted(tmp_path.glob("*.xml"))
    assert len(files) >= 5
    for path in files:
        model = mujoco.MjModel.from_xml_path(str(path))
        assert model.opt.timestep == pytest.approx(0.001024), path.name  # options inside each file
        data = mujoco.MjData(model)
        i = 0
        while data.time < 1.0:
            halton_controls(model, data, i)
            mujoco.mj_step(model, data)
            i += 1
        warnings = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}
        assert not warnings, (path.name, warnings)
        assert np.all(np.isfinite(data.qpos)), path.name


TYRE_CONTACTS = {"wheel_contact_1", "wheel_contact_2", "wheel_contact_3", "odometry_contact"}


def contacts_at_default_pose(model: mujoco.MjModel) -> list[tuple[str, str, float]]:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return [(model.geom(c.geom1).name, model.geom(c.geom2).name, float(c.dist)) for c in data.contact[:data.ncon]]


def test_no_exported_scene_starts_in_contact_with_its_arena(tmp_path):
    """At qpos0 only the tyres touch the floor, and not into it: the robot starts at its start pose."""
    assert main(["model", "export", "--out", str(tmp_path)]) == 0
    scenes = sorted(tmp_path.glob("scene*.xml"))
    assert len(scenes) == len(ARENAS)
    for path in scenes:
        model = mujoco.MjModel.from_xml_path(str(path))
        np.testing.assert_allclose(model.qpos0[:7], model.key("home").qpos[:7], err_msg=path.name)
        contacts = contacts_at_default_pose(model)
        assert {(a, b) for a, b, _ in contacts} == {("floor", tyre) for tyre in TYRE_CONTACTS}, path.name
        assert min(dist for _, _, dist in contacts) > -1e-4, path.name


@pytest.mark.parametrize("arena", list(ARENAS))
def test_the_twins_own_scenes_start_clear_of_their_arena(arena):
    contacts = contacts_at_default_pose(load_scene(arena, "tile").model)
    assert {(a, b) for a, b, _ in contacts} == {("floor", tyre) for tyre in TYRE_CONTACTS}
    assert min(dist for _, _, dist in contacts) > -1e-4


def test_render_writes_a_png_that_shows_the_robot(tmp_path):
    from PIL import Image

    out = tmp_path / "frame.png"
    result = run_twin("render", "--out", str(out), "--width", "320", "--height", "240")
    assert result.returncode == 0, result.stderr
    image = np.asarray(Image.open(out))
    assert image.shape == (240, 320, 3)
    assert image.std() > 10


def test_design_json_has_the_promised_keys_per_case(capsys):
    assert main(["design", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["cases"]) == {"1", "2", "3"}
    for case in report["cases"].values():
        for key in ("K", "A", "B", "K_c", "poles", "overshoot_pct", "peak_time_s", "settling_time_s", "rise_time_s"):
            assert key in case
    assert report["cases"]["2"]["K"] == 82


def test_design_table_and_root_locus(tmp_path, capsys):
    path = tmp_path / "locus.png"
    assert main(["design", "--root-locus", str(path), "--case", "1"]) == 0
    assert "closed-loop poles" in capsys.readouterr().out
    assert path.exists()


def test_version_is_the_package_metadata(capsys):
    import importlib.metadata

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"twin {importlib.metadata.version('durham-synchro-twin')}"


def test_view_serves_a_recording_in_the_web_viewer_on_loopback_until_interrupted(tmp_path):
    import signal
    import subprocess
    import sys
    import time
    import urllib.request

    from experiments.runner import run_experiment
    from twin.viewer import free_port

    run_experiment("drive-square", tmp_path / "square", quick=True, progress=False)
    port = free_port()
    env = dict(os.environ, DISPLAY="", WAYLAND_DISPLAY="", PYTHONUNBUFFERED="1")
    server = subprocess.Popen([sys.executable, "-m", "cli", "view", str(tmp_path / "square" / "recording.rrd"),
                               "--port", str(port)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    try:
        line = server.stdout.readline()
        assert line.startswith(f"open http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"), line
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as page:
            assert page.status == 200 and b"Rerun" in page.read()
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/re_viewer_bg.wasm", timeout=10) as wasm:
            assert wasm.status == 200 and wasm.read(4) == b"\x00asm"  # the viewer itself is served
    finally:
        server.send_signal(signal.SIGINT)
        _, err = server.communicate(timeout=30)
    assert server.returncode == 130 and "no display here" in err and "Traceback" not in err
    time.sleep(1.0)
    with pytest.raises(OSError):  # the viewer stopped with it: nothing answers on the port
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2)


def test_view_refuses_what_is_not_a_recording(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nothing.rrd")]) == 2
    assert "no recording at" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "notes.txt")]) == 2
    assert "ends in .rrd" in capsys.readouterr().err


def test_the_command_registry_names_exactly_the_command_modules():
    from pathlib import Path

    from cli.commands import COMMANDS

    folder = Path(__file__).resolve().parent.parent / "cli" / "commands"
    assert set(COMMANDS) == {p.stem for p in folder.glob("*.py")} - {"__init__"}


HEAVY = ("numba", "mujoco", "scipy", "control", "matplotlib", "rerun")


@pytest.mark.parametrize("argv", [["--version"], ["--help"]])
def test_help_and_version_start_at_once_without_the_commands_stacks(argv):
    """`twin --help` and `--version` import no command's stack (issue 26: they took 3-4 s)."""
    import time

    script = ("import sys\nfrom cli.main import main\ntry:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
              f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r}))")
    done = subprocess.run([sys.executable, "-c", script, *argv], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip().endswith("[]"), done.stdout[-300:]
    times = []
    for _ in range(3):
        start = time.perf_counter()
        assert run_twin(*argv).returncode == 0
        times.append(time.perf_counter() - start)
    assert min(times) < 1.0, times  # 0.2-0.4 s on the 2-core machine; loose for a loaded one


@pytest.mark.parametrize("delay_s", [0.2, 0.5, 1.5])
def test_ctrl_c_while_the_command_loads_is_one_line_and_exit_130(tmp_path, delay_s):
    import signal
    import time

    process = subprocess.Popen([sys.executable, "-m", "cli", "run", "drive-square", "--quick", "--out",
                                str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay_s)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130 and "Traceback" not in err, err[-2000:]
    assert err.strip().splitlines()[-1].startswith("twin: stopped by SIGINT"), err
