"""The twin's own linearisation (benchmarks/twin_modes.py), which found why the 2.048 ms step
diverges (the model card's "The 2.048 ms step"), and the timestep study's parameter changes."""

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from model.params import DEFAULT_PARAMS
from twin.runtime import Twin, TwinConfig

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
try:
    from timestep_study import RELATIVE_TOLERANCE, _scalars, compare_figures
    from twin_modes import STEER_TURN_COUNTS, VARIANTS, largest, twin_transition
finally:
    sys.path.pop(0)


@pytest.fixture(scope="module")
def steering() -> Twin:
    """The twin 0.15 s into a 30-degree turn of the wheels, at the model's 1.024 ms step."""
    twin = Twin(TwinConfig(), DEFAULT_PARAMS)
    twin.run_for(1.0)
    twin.hardware.steering.move_to(STEER_TURN_COUNTS)
    twin.run_for(0.15)
    return twin


def test_the_steering_rotor_overshoots_at_the_coarse_step_and_not_at_the_models(steering):
    """The stepper's explicit torque law on its light rotor, with the belt: stable at 1.024 ms, an
    eigenvalue beyond -1 carried by the rotor at 2.048 ms (the bare physics shows neither)."""
    (_, fine, _), = largest(*twin_transition(steering, 0.001024))
    assert fine < 1.0
    (value, coarse, carriers), = largest(*twin_transition(steering, 0.002048))
    assert coarse > 1.5 and value.real < -1.5 and carriers[0] == "v:steer_motor"


def test_three_elements_make_the_coarse_steps_modes(steering):
    """The rotor told to the implicit integrator takes its mode away but leaves a drive shaft's
    on the backlash spring (which shaft's grows most moves with the friction's fit); with the
    backlash on the wheel side and the short belt span at half its stiffness, nothing grows at
    2.048 ms."""
    rows = largest(*twin_transition(steering, 0.002048, VARIANTS["rotor implicit"]), top=3)
    growing = [carriers for _, modulus, carriers in rows if modulus > 1.0]
    assert growing and all("v:steer_motor" not in c for c in growing) and growing[0][0].startswith("v:drive_shaft_")
    (_, modulus, _), = largest(*twin_transition(
        steering, 0.002048, VARIANTS["rotor implicit, backlash on the wheel, short span 1/2"]))
    assert modulus < 1.0


def test_the_timestep_study_refuses_an_unknown_parameter_in_one_line():
    bad = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "timestep_study.py"), "--set", "steering.belt=1"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown parameter path 'steering.belt'" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_the_timestep_study_reads_every_number_of_a_typed_result():
    """The experiments return dataclasses (experiments/registry.py), nested in dicts."""

    @dataclass
    class Case:
        rise_time_s: float
        saturated: bool

    @dataclass
    class Result:
        cases: dict
        closure_error_m: float
        note: str

    flat: dict = {}
    _scalars("", Result({"1": Case(0.3, True), "2": Case(0.4, False)}, 0.006, "text"), flat)
    assert flat == {"cases.1.rise_time_s": 0.3, "cases.2.rise_time_s": 0.4, "closure_error_m": 0.006}


def test_the_studies_judge_a_figure_by_one_tolerance():
    """The timestep study and the step-cost study's option figures (benchmarks/step_cost.py) judge
    a moved figure by the same rule: within RELATIVE_TOLERANCE of it, the seed and the clocks aside."""
    before = {"a.closure_error_m": 1.0, "a.seed": 0.0, "a.sim_time_s": 3.0, "b.overshoot_pct": 20.0}
    after = {"a.closure_error_m": 1.0 + 0.5 * RELATIVE_TOLERANCE, "a.seed": 1.0, "a.sim_time_s": 9.0,
             "b.overshoot_pct": 20.0 * (1 + 2 * RELATIVE_TOLERANCE)}
    verdicts: list[bool] = []
    rows = compare_figures(before, after, verdicts)
    assert verdicts == [True, False] and [row.split(" | ")[0] for row in rows] == ["| a.closure_error_m", "| b.overshoot_pct"]
    assert rows[1].endswith("| **outside** |")
    outside: list[bool] = []
    assert compare_figures(before, after, outside, only_outside=True) == rows[1:] and outside == verdicts
