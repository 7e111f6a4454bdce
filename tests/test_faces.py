"""Above the runtime, a twin is reached through its three faces only (issue 28): the robot's
interface ``twin.robot``, the bench ``twin.hardware`` and ``twin.experimenter``, besides the
clock (``run_for``, ``run_until``, ``time_s``, ``chip_period_s``), ``params`` and ``config``.

The test walks the code of the layers above ``twin/`` as tests/test_layers.py does: every name
bound to a twin (``twin``, ``self.twin``, ``env.twin``, ``x._twin``, a name assigned from
``Twin(...)`` or ``make_twin(...)``, a parameter annotated ``Twin``) may be followed only by
those attributes."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ABOVE_THE_RUNTIME = ("experiments", "envs", "calibration", "reports", "cli", "examples")
FACES = {"robot", "hardware", "experimenter"}
CLOCK = {"run_for", "run_until", "time_s", "chip_period_s"}
ALLOWED = FACES | CLOCK | {"params", "config"}
TWIN_NAMES = {"twin"}  # a name or attribute spelt so is a twin wherever it appears above the runtime


def _is_twin_call(node: ast.AST) -> bool:
    """``Twin(...)`` or ``<anything>.make_twin(...)``."""
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    return (isinstance(f, ast.Name) and f.id in ("Twin", "make_twin")) or (
        isinstance(f, ast.Attribute) and f.attr == "make_twin")


def _annotated_twin(annotation: ast.AST | None) -> bool:
    if annotation is None:
        return False
    text = ast.unparse(annotation)
    return text.strip("'\"").split("|")[0].strip() in ("Twin", "Twin | None")


def _twin_names(tree: ast.AST) -> set[str]:
    """The plain names this module binds to a twin."""
    names = set(TWIN_NAMES)
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and _is_twin_call(node.value):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and (
                _is_twin_call(node.value) or _annotated_twin(node.annotation)):
            names.add(node.target.id)
        elif isinstance(node, ast.arg) and _annotated_twin(node.annotation):
            names.add(node.arg)
    return names


def _is_twin(node: ast.AST, names: set[str]) -> bool:
    """A twin's name, an environment's twin (``self.twin``, ``env.twin``, ``self._env.twin``,
    ``env.unwrapped.twin``, ``x._twin``) or a twin made on the spot. A result's field called
    ``twin`` (``r.twin``, a run's figures) is not one."""
    if isinstance(node, ast.Name):
        return node.id in names
    if isinstance(node, ast.Attribute):
        owner = node.value
        owner_name = owner.id if isinstance(owner, ast.Name) else owner.attr if isinstance(owner, ast.Attribute) else ""
        return node.attr == "_twin" or (node.attr == "twin" and (
            owner_name in ("self", "env", "unwrapped") or owner_name.endswith("_env")))
    return _is_twin_call(node)


def reach_ins(source: str, where: str) -> list[str]:
    """Every attribute of a twin in ``source`` outside the faces, the clock, params and config."""
    tree = ast.parse(source)
    names = _twin_names(tree)
    return [f"{where}:{node.lineno} .{node.attr}" for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and _is_twin(node.value, names) and node.attr not in ALLOWED]


def test_nothing_above_the_runtime_reaches_past_the_faces():
    found = []
    for package in ABOVE_THE_RUNTIME:
        for path in sorted((ROOT / package).rglob("*.py")):
            found += reach_ins(path.read_text(), str(path.relative_to(ROOT)))
    assert not found, found


@pytest.mark.parametrize("source", [
    "def run(context):\n    twin = context.make_twin(config)\n    twin.eeruf.start(None)\n",
    "def run(context):\n    rig = Twin(config)\n    rig.scheduler.every(1.0, print, 'p')\n",
    "def listen(t: Twin):\n    t.round_listeners.append(print)\n",
    "class Env:\n    def step(self):\n        return self.twin.data.qpos\n",
    "def render(env):\n    return env.unwrapped._twin.scene\n",
])
def test_the_walk_finds_a_reach_in(source):
    assert reach_ins(source, "planted")


def test_the_walk_lets_the_faces_and_the_clock_through():
    source = ("def run(context):\n    twin = context.make_twin(config)\n    twin.hardware.sensing.start(None)\n"
              "    twin.run_for(1.0)\n    return twin.experimenter.truth.xy, twin.robot.odometry, twin.params\n")
    assert reach_ins(source, "faces") == []
