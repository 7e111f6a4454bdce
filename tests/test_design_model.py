"""The linear design model reproduces the thesis's predictions, and the emulated chip agrees with it."""

import control
import numpy as np
import pytest

from controllers.design import (
    DESIGN_COMPENSATORS, SAMPLE_PERIOD_S, THESIS_PREDICTIONS, ContinuousCompensator, continuous_to_registers,
    design_case, discrete_closed_loop, plant_tf, registers_to_continuous, root_locus_figure,
)
from controllers.hctl1100 import HCTL1100
from controllers.host_api import COMPENSATOR_CASES, MotionController


def close(value, reference, rel=0.02):
    return abs(value - reference) <= rel * abs(reference)


def test_plant_is_eq_7_5():
    num, den = control.tfdata(plant_tf())
    assert num[0][0][-1] == pytest.approx(31.725)
    np.testing.assert_allclose(den[0][0], [0.15, 1.0, 0.0])


@pytest.mark.parametrize("case", ["1", "2", "3"])
def test_closed_loop_poles_match_the_thesis_within_two_percent(case):
    poles = sorted((complex(*p) for p in design_case(case)["poles"] if abs(p[0]) < 1000), key=lambda p: (p.real, p.imag))
    printed = sorted((complex(*p) for p in THESIS_PREDICTIONS[case]["poles"]), key=lambda p: (p.real, p.imag))
    assert len(poles) == len(printed)
    for ours, theirs in zip(poles, printed):
        assert close(ours.real, theirs.real), (ours, theirs)
        if theirs.imag:
            assert close(ours.imag, theirs.imag), (ours, theirs)


def test_case_1_overshoot_and_peak_time_match_the_thesis():
    d = design_case("1")
    assert close(d["overshoot_pct"], 19.6), d["overshoot_pct"]
    assert close(d["peak_time_s"], 0.486), d["peak_time_s"]
    assert close(d["natural_frequency_rad_s"], 7.27) and close(d["damping"], 0.46)
    # The thesis's settling times are the 3/sigma formula: reproduced exactly by the formula.
    assert close(d["second_order_formulas"]["settling_time_s"], 0.90)


def test_case_2_printed_figures_are_the_dominant_pairs_second_order_formulas():
    f = design_case("2")["second_order_formulas"]
    assert close(f["natural_frequency_rad_s"], 7.95) and close(f["damping"], 0.816)
    assert close(f["overshoot_pct"], 1.18) and close(f["settling_time_s"], 0.46)


def test_kc_from_the_registers_matches_the_thesis_table():
    for case in ("1", "2", "3"):
        k, a, b = COMPENSATOR_CASES[case]
        assert close(registers_to_continuous(k, a, b).k_c, THESIS_PREDICTIONS[case]["K_c"], rel=0.005), case


def test_register_mapping_round_trips_and_quantises_the_design():
    # The design compensator (zero -10, pole -2000) maps to case 2's registers, and back to a
    # zero at -9.63: the chip's 8-bit zero register cannot hold -10 exactly.
    assert continuous_to_registers(DESIGN_COMPENSATORS["2"]) == (82, 251, 88)
    assert continuous_to_registers(DESIGN_COMPENSATORS["3"]) == (23, 251, 88)
    back = registers_to_continuous(82, 251, 88)
    assert -1 / back.a == pytest.approx(-9.63, abs=0.01)
    assert -1 / back.b == pytest.approx(-2000, rel=0.001)
    with pytest.raises(ValueError, match="outside the chip's 0..255"):
        continuous_to_registers(ContinuousCompensator(100.0, 0.1, 0.0005))


def emulated_step(case: str, step_counts: int, seconds: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """The emulated chip closing the loop round the linear plant (exact ZOH), encoder quantised."""
    plant = control.ss(control.c2d(control.ss(plant_tf()), SAMPLE_PERIOD_S, method="zoh"))
    a, b, c = np.asarray(plant.A), np.asarray(plant.B), np.asarray(plant.C)
    chip = HCTL1100("drive")
    host = MotionController(chip)
    host.initialise(case)
    chip.sample(0)
    host.move_to(step_counts)
    x = np.zeros((a.shape[0], 1))
    ys = []
    for _ in range(int(seconds / SAMPLE_PERIOD_S)):
        y = float((c @ x)[0, 0])
        ys.append(y)
        mc = chip.sample(int(np.floor(y)))
        u = max(-100, min(100, mc))  # the PWM saturates at 100%
        x = a @ x + b * u
    return np.arange(len(ys)) * SAMPLE_PERIOD_S, np.array(ys)


def test_emulated_chip_in_case_1_matches_the_discrete_design_model():
    step = 300  # MC starts at 75: the linear range
    t, y_chip = emulated_step("1", step)
    _, y_model = control.step_response(discrete_closed_loop("1"), t)
    y_model = step * np.asarray(y_model).ravel()
    assert np.max(np.abs(y_chip - y_model)) < 0.04 * step
    assert np.max(y_chip) == pytest.approx(np.max(y_model), rel=0.03)
    assert np.argmax(y_chip) == pytest.approx(np.argmax(y_model), abs=8)  # first peak within 16 ms


def test_a_larger_gain_gives_a_faster_rise():
    t, slow = emulated_step("3", 300)
    _, fast = emulated_step("2", 300)
    assert np.argmax(fast >= 270) < np.argmax(slow >= 270)


def test_root_locus_figure_marks_the_cases_poles(tmp_path):
    fig = root_locus_figure("2")
    path = tmp_path / "locus.png"
    fig.savefig(path)
    assert path.stat().st_size > 10_000
