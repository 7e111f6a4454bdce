"""The folders are the layers (README "Layout"): the import contracts hold, no project import
hides in a function, and the robot's software reaches the robot only through its interface."""

from __future__ import annotations

import ast
import inspect
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from importlinter import cli as importlinter_cli

from navigation.onboard import mapping
from twin.robot import RobotConstants, RobotInterface
from twin.runtime import GroundTruth, Twin, TwinConfig

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("model", "controllers", "twin", "navigation", "simulator2d", "experiments", "envs", "calibration", "reports",
            "cli")


def test_the_import_contracts_are_kept(monkeypatch):
    """import-linter's layers contract (bottom to top: model, controllers, twin, navigation and
    simulator2d, experiments, calibration, reports, cli) and the robot's-software contract, as
    pyproject.toml declares them."""
    monkeypatch.chdir(ROOT)
    assert importlinter_cli.lint_imports(config_filename=str(ROOT / "pyproject.toml")) == importlinter_cli.EXIT_STATUS_SUCCESS


def _imports(path: Path, tree: ast.AST | None = None):
    tree = tree or ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield node, [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            yield node, [node.module or ""]


def test_no_project_import_hides_in_a_function():
    """An import of the project's own modules inside a function would dodge the layers; only
    third-party imports may wait for the function that needs them (matplotlib, rerun)."""
    hidden = []
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            tree = ast.parse(path.read_text())
            in_functions = {id(inner) for node in ast.walk(tree)
                            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
                            for inner in ast.walk(node)}
            for node, names in _imports(path, tree):
                if id(node) in in_functions and any(n.split(".")[0] in PACKAGES for n in names):
                    hidden.append(f"{path.relative_to(ROOT)}:{node.lineno} {names}")
    assert not hidden, hidden


BY_NAME_ALLOWED = {
    "cli/main.py",  # the command line loads the one command that runs (cli/README.md)
    "experiments/registry.py",  # the suite's modules register themselves when first asked for
}


def _imports_by_name(path: Path):
    """Calls of ``importlib.import_module`` or ``__import__`` in ``path`` (line numbers)."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            if name in ("import_module", "__import__"):
                yield node.lineno


def test_only_the_command_line_imports_by_name():
    """An import by name is invisible to import-linter, so it is allowed where it loads modules
    of its own package only: the command line's loader, which imports the module of the command
    that runs (cli/commands/, the top layer) so that `twin --help` and `--version` need none of
    the commands' stacks, and the experiment registry, which imports its suite. The modules they
    load import what they need at their top, where the contracts see it."""
    found = {str(path.relative_to(ROOT)) for package in PACKAGES for path in (ROOT / package).rglob("*.py")
             if any(_imports_by_name(path))}
    assert found == BY_NAME_ALLOWED, found


def test_the_contract_fails_on_an_upward_import(tmp_path, monkeypatch):
    """The layers contract can fail: the same configuration over a copy of the tree in which the
    model imports the command line reports a broken contract."""
    import shutil

    for package in PACKAGES:
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "model" / "upward.py").write_text("import cli.main  # noqa: F401\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [m for m in list(__import__("sys").modules) if m.split(".")[0] in PACKAGES]:
        monkeypatch.delitem(__import__("sys").modules, name)
    assert importlinter_cli.lint_imports(config_filename=str(tmp_path / "pyproject.toml")) != importlinter_cli.EXIT_STATUS_SUCCESS


def test_the_robots_software_imports_only_its_own_and_the_published_figures():
    """navigation/ (the robot's software) imports of this project only navigation itself, the
    interface (twin.robot) and the thesis's published figures (model.thesis, model.checks)."""
    allowed = ("navigation", "twin.robot", "model.thesis", "model.checks")
    for path in (ROOT / "navigation").rglob("*.py"):
        for _, names in _imports(path):
            for name in names:
                if name.split(".")[0] in PACKAGES:
                    assert name.startswith(allowed), f"{path.relative_to(ROOT)} imports {name}"
                assert name.split(".")[0] not in ("mujoco", "dm_control"), f"{path} imports {name}"


def test_the_robots_software_touches_no_private_attribute_of_anything_but_itself():
    """The interface keeps its links to the twin private; the robot's code reads ``_x`` only on
    ``self`` (or ``cls``), so it cannot take that way round."""
    for path in (ROOT / "navigation").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                assert isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"), \
                    f"{path.relative_to(ROOT)}:{node.lineno} reads .{node.attr}"


FORBIDDEN_TYPES = (Twin, GroundTruth, mujoco.MjData, mujoco.MjModel)


def _reachable(root, depth: int = 6):
    """Every object reachable from ``root`` through public attributes (properties read), items
    of containers and values of dicts."""
    seen, stack, found = set(), [(root, depth)], []
    while stack:
        obj, left = stack.pop()
        if id(obj) in seen or left < 0:
            continue
        seen.add(id(obj))
        found.append(obj)
        if isinstance(obj, (str, bytes, int, float, bool, type(None), np.ndarray)):
            continue
        if isinstance(obj, dict):
            stack += [(v, left - 1) for v in obj.values()]
            continue
        if isinstance(obj, (list, tuple, set, frozenset)):
            stack += [(v, left - 1) for v in obj]
            continue
        for name in dir(obj):
            if name.startswith("_"):
                continue
            try:
                value = getattr(obj, name)
            except Exception:  # a property that cannot be read here
                continue
            if inspect.ismethod(value) or inspect.isfunction(value) or inspect.isbuiltin(value):
                continue
            stack.append((value, left - 1))
    return found


def test_the_interface_reaches_neither_the_truth_nor_mujocos_state():
    """Walking the robot interface's public surface finds no twin, ground truth, MjData or
    MjModel, and no array that is a view of MuJoCo's state."""
    twin = Twin(TwinConfig(seed=0))
    twin.run_for(0.05)
    physics = [twin.experimenter.truth.data.qpos, twin.experimenter.truth.data.qvel, twin.experimenter.truth.data.sensordata, twin.experimenter.truth.data.ctrl]
    for obj in _reachable(twin.robot):
        assert not isinstance(obj, FORBIDDEN_TYPES), f"the interface reaches a {type(obj).__name__}"
        if isinstance(obj, np.ndarray):
            assert not any(np.shares_memory(obj, p) for p in physics), "the interface reaches MuJoCo's arrays"


def test_the_interface_has_no_public_door_to_the_twin():
    """Its attributes are the constants; the rest are the robot's calls; nothing else can be set."""
    twin = Twin(TwinConfig(seed=0))
    assert isinstance(twin.robot, RobotInterface) and not hasattr(twin.robot, "__dict__")
    with pytest.raises(AttributeError):
        twin.robot.twin = twin  # slots: no attribute can be added to smuggle the twin in


def test_the_robots_constants_come_from_the_parameter_set():
    twin = Twin(TwinConfig(seed=0))
    c = twin.robot.constants
    assert c == RobotConstants.from_params(twin.params, twin.config.eeruf.mode)
    assert c.counts_per_wheel_degree == 30.0 and c.sonar_count == 8 and c.sonar_reach_m == 10.5
    assert c.chip_period_s == pytest.approx(2.048e-3) and c.head_step_rad == pytest.approx(math.radians(0.75))
    assert c.velocity_register(0.085) == 2  # §8.3's 8.5 cm/s: 0.085 x 10575 x 2.048 ms = 1.84 counts a sample


def test_a_behaviour_runs_through_the_interface_alone():
    """A mapping behaviour given only the interface drives the chips: the robot moves."""
    twin = Twin(TwinConfig(arena="rectangle", seed=0))
    mapper = mapping.BehaviourMapper(twin.robot, 0.4, "rectangle")
    twin.robot.install(mapper)
    start = twin.experimenter.truth.xy.copy()
    twin.hardware.sensing.start(None)
    twin.run_for(6.0)
    assert len(mapper.map.nodes) >= 3 and np.hypot(*(twin.experimenter.truth.xy - start)) > 0.05
    twin.robot.install(None)
    assert twin._host.behaviour is None
