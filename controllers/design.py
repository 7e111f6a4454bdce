"""The linear design model of the drive loop (§7.2, Fig 7.1, eq 7.1-7.6), with python-control.

Blocks: compensator G_c(s) = K_c (1 + a s) / (1 + b s) producing the PWM motor command;
amplifier K_a = 24 V / 200 counts = 0.12 V/count (eq 7.3); motor and load
G(s) = K_MV / (s (T_M s + 1)) m/V (eq 7.4); encoder E = 10575 counts/m. So the plant is
G_p(s) = K_a E K_MV / (s (T_M s + 1)) = 31.725 / (s (0.15 s + 1)) (eq 7.5).

The chip's filter D(z) = (K/4)(z - A/256)/(z + B/256) (data sheet form, see
controllers/hctl1100.py) maps to G_c(s) by Tustin's rule s = 2 (z - 1) / (T (z + 1)) without
pre-warping (eq 7.6): zero z_A = A/256 <-> s = -1/a, pole z_B = -B/256 <-> s = -1/b, and the
gains agree at DC: K_c = (K/4)(1 - A/256)/(1 + B/256). The thesis's predictions are those of
the continuous loop G_c G_p / (1 + G_c G_p); the discrete loop (chip filter with the plant
sampled through a zero-order hold) is what the emulated chip should reproduce.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from controllers.hctl1100 import PWM_FULL_SCALE
from controllers.host_api import COMPENSATOR_CASES
from model.drive_motor import drive_motor_constants
from model.params import DEFAULT_PARAMS, RobotParams
from model.thesis import DESIGN_PREDICTIONS as THESIS_PREDICTIONS

SAMPLE_PERIOD_S = DEFAULT_PARAMS.controller.chip_period_s  # §7.2: 2.048 ms
_SUPPLY_V = DEFAULT_PARAMS.drive.supply_voltage_v  # §6.4, eq 7.3: 12 V across the bridge at full duty
AMPLIFIER_V_PER_COUNT = (_SUPPLY_V - (-_SUPPLY_V)) / (PWM_FULL_SCALE - (-PWM_FULL_SCALE))  # eq 7.3: K_a = 0.12
DRIVE_CASES = ("1", "2", "3")

@dataclass(frozen=True)
class ContinuousCompensator:
    """G_c(s) = K_c (1 + a s) / (1 + b s); a, b in seconds (b = 0: no pole)."""

    k_c: float
    a: float
    b: float

    def tf(self) -> control.TransferFunction:
        return control.tf([self.k_c * self.a, self.k_c], [self.b, 1.0]) if self.b > 0 else \
            control.tf([self.k_c * self.a, self.k_c], [1.0])


def _tustin_s_of_z(z: float, period: float) -> float:
    return 2.0 / period * (z - 1.0) / (z + 1.0)


def _tustin_z_of_s(s: float, period: float) -> float:
    return (1.0 + s * period / 2.0) / (1.0 - s * period / 2.0)


def registers_to_continuous(k: int, a_reg: int, b_reg: int, period: float = SAMPLE_PERIOD_S) -> ContinuousCompensator:
    """(K, A, B) of the chip -> (K_c, a, b) of G_c(s) by Tustin's rule."""
    zero_z, pole_z = a_reg / 256.0, -b_reg / 256.0
    k_c = (k / 4.0) * (1.0 - zero_z) / (1.0 - pole_z)
    a = -1.0 / _tustin_s_of_z(zero_z, period) if a_reg else 0.0
    b = -1.0 / _tustin_s_of_z(pole_z, period) if b_reg else 0.0
    if not a_reg:  # zero at z = 0 is s = -2/T: a = T/2
        a = period / 2.0
    if not b_reg:
        b = period / 2.0
    return ContinuousCompensator(k_c, a, b)


def continuous_to_registers(comp: ContinuousCompensator, period: float = SAMPLE_PERIOD_S) -> tuple[int, int, int]:
    """(K_c, a, b) -> the nearest chip registers (K, A, B), each 0..255."""
    zero_z = _tustin_z_of_s(-1.0 / comp.a, period) if comp.a > 0 else 0.0
    pole_z = _tustin_z_of_s(-1.0 / comp.b, period) if comp.b > 0 else 0.0
    a_reg = int(round(256 * zero_z))
    b_reg = int(round(-256 * pole_z))
    k = int(round(4.0 * comp.k_c * (1.0 + b_reg / 256.0) / (1.0 - a_reg / 256.0)))
    for name, value in (("K", k), ("A", a_reg), ("B", b_reg)):
        if not 0 <= value <= 255:
            raise ValueError(f"{name} = {value} is outside the chip's 0..255 for {comp}")
    return k, a_reg, b_reg


def plant_tf(params: RobotParams = DEFAULT_PARAMS) -> control.TransferFunction:
    """G_p(s) = K_a E K_MV / (s (T_M s + 1)) in counts per motor-command count (eq 7.5)."""
    d = params.drive
    gain = AMPLIFIER_V_PER_COUNT * params.odometry.counts_per_m * d.velocity_per_volt_m_per_v_s
    return control.tf([gain], [d.mechanical_time_constant_s, 1.0, 0.0])


def chip_filter_tf(k: int, a_reg: int, b_reg: int, period: float = SAMPLE_PERIOD_S) -> control.TransferFunction:
    """D(z) = (K/4)(z - A/256)/(z + B/256) (data sheet form)."""
    return control.tf([k / 4.0, -k / 4.0 * a_reg / 256.0], [1.0, b_reg / 256.0], period)


# The compensators the thesis designed in s (§7.2, controllers.md): case 1 proportional; cases 2
# and 3 a lead with its zero at -10 and its pole at -2000 rad/s, with the thesis's K_c. The
# chip's 8-bit registers quantise them (A = 251 puts the zero at -9.63): both are reported.
DESIGN_COMPENSATORS = {
    "1": ContinuousCompensator(0.25, 0.0, 0.0),
    "2": ContinuousCompensator(0.2979, 1.0 / 10.0, 1.0 / 2000.0),
    "3": ContinuousCompensator(0.0836, 1.0 / 10.0, 1.0 / 2000.0),
}


def _open_loop(comp: ContinuousCompensator, params: RobotParams) -> control.TransferFunction:
    if comp.a == 0.0 and comp.b == 0.0:
        return control.tf([comp.k_c], [1.0]) * plant_tf(params)
    return comp.tf() * plant_tf(params)


def continuous_closed_loop(case: str, params: RobotParams = DEFAULT_PARAMS, quantised: bool = False
                           ) -> control.TransferFunction:
    """Unity feedback of G_c G_p with the thesis's design compensator, or (``quantised``) the
    continuous equivalent of the chip's registers."""
    if quantised:
        k, a, b = COMPENSATOR_CASES[case]
        comp = registers_to_continuous(k, a, b)
        if not (a or b):
            comp = ContinuousCompensator(comp.k_c, 0.0, 0.0)
    else:
        comp = DESIGN_COMPENSATORS[case]
    return control.feedback(_open_loop(comp, params), 1)


def discrete_closed_loop(case: str, params: RobotParams = DEFAULT_PARAMS,
                         period: float = SAMPLE_PERIOD_S) -> control.TransferFunction:
    """The chip's filter with the plant sampled through a zero-order hold."""
    k, a, b = COMPENSATOR_CASES[case]
    plant_z = control.c2d(plant_tf(params), period, method="zoh")
    return control.feedback(chip_filter_tf(k, a, b, period) * plant_z, 1)


def friction_dead_band_m(case: str, params: RobotParams = DEFAULT_PARAMS) -> float:
    """How far from the command (m) the drive can come to rest in Position Control: the position
    error at which the compensator's DC gain K_c, through the amplifier and the motor at rest
    (stall torque per count K V / (R 100) in either bridge), only balances the gearbox's breakaway
    friction (DriveParams.gearbox_breakaway_nm): the thesis's "static friction" (§7.2a)."""
    k_c = registers_to_continuous(*COMPENSATOR_CASES[case]).k_c
    motor = drive_motor_constants(params)
    torque_per_count = motor.stall_torque_nm / PWM_FULL_SCALE
    counts = params.drive.gearbox_breakaway_nm / (torque_per_count * k_c)
    return counts / params.odometry.counts_per_m


def step_metrics(t: np.ndarray, y: np.ndarray, final: float | None = None) -> dict[str, float]:
    """Step-response figures with python-control's ``step_info``: rise 10-90% of the final
    value, overshoot over it, time to the peak, settling to 5%; and the final value (the last
    sample unless given)."""
    y = np.asarray(y, dtype=float).ravel()
    final = float(y[-1]) if final is None else float(final)
    info = control.step_info(y, T=np.asarray(t, dtype=float), yfinal=final, SettlingTimeThreshold=0.05,
                             RiseTimeLimits=(0.1, 0.9))
    overshoot = float(info["Overshoot"])
    return {"rise_time_s": float(info["RiseTime"]), "overshoot_pct": overshoot,
            # an overdamped response has no first peak
            "peak_time_s": float(info["PeakTime"]) if overshoot > 0 else None,
            "settling_time_s": float(info["SettlingTime"]), "final_value": final}


def second_order_formulas(real: float, imag: float) -> dict[str, float]:
    """The textbook figures of a complex pole pair, which is how the thesis's printed overshoot,
    peak and settling times were obtained (they ignore the lead's zero)."""
    wn = math.hypot(real, imag)
    zeta = -real / wn
    return {"overshoot_pct": 100.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta * zeta)),
            "peak_time_s": math.pi / abs(imag), "settling_time_s": 3.0 / -real, "damping": zeta,
            "natural_frequency_rad_s": wn, "rise_time_0_100_s": (math.pi - math.acos(zeta)) / abs(imag)}


def _loop_summary(loop: control.TransferFunction, horizon_s: float = 4.0) -> dict:
    poles = sorted(control.poles(loop), key=lambda p: (round(p.real, 9), -p.imag))
    if loop.isdtime():
        period = loop.dt
        poles = [complex(np.log(complex(p)) / period) for p in poles if abs(p) > 1e-12]
        t = np.arange(0.0, horizon_s, period)
    else:
        t = np.linspace(0.0, horizon_s, 8001)
    _, y = control.step_response(loop, t)
    metrics = step_metrics(t, np.asarray(y).ravel(), 1.0)
    dominant = [p for p in poles if abs(p.real) < 1000]
    pair = [p for p in poles if p.imag > 0 and abs(p.real) < 1000]
    return {
        "poles": [[float(p.real), float(p.imag)] for p in poles],
        "second_order_formulas": second_order_formulas(pair[0].real, pair[0].imag) if pair else None,
        "natural_frequency_rad_s": float(min(abs(p) for p in dominant)) if dominant else None,
        "damping": float(min(-p.real / abs(p) for p in dominant)) if dominant else None,
        **{key: metrics[key] for key in ("overshoot_pct", "peak_time_s", "settling_time_s", "rise_time_s")},
    }


def design_case(case: str, params: RobotParams = DEFAULT_PARAMS) -> dict:
    """One drive case: the chip's registers and their K_c; the closed loop of the thesis's design
    compensator (poles, damping, step metrics: rise 10-90%, 5% settling); and the same for the
    chip's quantised registers, continuous and discrete (ZOH plant, poles mapped by ln z / T)."""
    k, a, b = COMPENSATOR_CASES[case]
    comp = registers_to_continuous(k, a, b)
    design = DESIGN_COMPENSATORS[case]
    return {
        "K": k, "A": a, "B": b, "K_c": comp.k_c, "thesis_K_c": THESIS_PREDICTIONS[case]["K_c"],
        "zero_rad_s": -1.0 / design.a if design.a else None, "pole_rad_s": -1.0 / design.b if design.b else None,
        **_loop_summary(continuous_closed_loop(case, params)),
        "quantised": {"zero_rad_s": -1.0 / comp.a if a else None, "pole_rad_s": -1.0 / comp.b if b else None,
                      **_loop_summary(continuous_closed_loop(case, params, quantised=True))},
        "discrete": _loop_summary(discrete_closed_loop(case, params)),
    }


def design_report(params: RobotParams = DEFAULT_PARAMS) -> dict:
    return {"cases": {case: design_case(case, params) for case in DRIVE_CASES}}


def root_locus_figure(case: str = "2", params: RobotParams = DEFAULT_PARAMS):
    """A matplotlib figure of the root locus of case ``case``'s compensator and plant, the
    case's gain marked (python-control's ``root_locus_map``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k, a, b = COMPENSATOR_CASES[case]
    comp = registers_to_continuous(k, a, b)
    shape = ContinuousCompensator(1.0, comp.a, comp.b).tf() if (a or b) else control.tf([1.0], [1.0])
    loop = shape * plant_tf(params)
    gains = np.concatenate([np.linspace(0, 2 * comp.k_c, 400), np.linspace(2 * comp.k_c, 40 * comp.k_c, 400)])
    locus = control.root_locus_map(loop, gains)
    fig, ax = plt.subplots(figsize=(6, 5))
    roots = np.asarray(locus.loci)
    ax.plot(roots.real.ravel(), roots.imag.ravel(), ".", ms=2, color="tab:blue", label="closed-loop poles, K_c 0..40x")
    open_poles = control.poles(loop)
    ax.plot(open_poles.real, open_poles.imag, "x", color="tab:red", label="open-loop poles")
    zeros = control.zeros(loop)
    if len(zeros):
        ax.plot(zeros.real, zeros.imag, "o", mfc="none", color="tab:red", label="open-loop zero")
    chosen = control.poles(control.feedback(comp.tf() * plant_tf(params) if (a or b) else comp.k_c * plant_tf(params), 1))
    ax.plot(chosen.real, chosen.imag, "ko", label=f"case {case}: K = {k} (K_c = {comp.k_c:.4f})")
    ax.set_xlim(-25, 2)
    ax.set_ylim(-15, 15)
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.set_xlabel("real (1/s)")
    ax.set_ylabel("imaginary (rad/s)")
    ax.set_title(f"Root locus of the drive loop, case {case} compensator (§7.2)")
    ax.legend(loc="upper left")
    fig.tight_layout()
    return fig


def format_design(report: dict) -> str:
    """The human table of :func:`design_report`, beside the thesis's printed predictions."""
    lines = ["Linear design model of the drive loop (§7.2): continuous loop with the thesis's design compensator",
             f"{'case':<5}{'K':>4}{'A':>5}{'B':>4} {'K_c (thesis)':>16}  {'closed-loop poles (1/s)':<36}"
             f"{'zeta':>6}{'wn':>7}{'OS %':>7}{'t_p s':>7}{'t_s5% s':>8}{'t_r s':>7}"]
    for case, d in report["cases"].items():
        poles = ", ".join(f"{re:.3f}{im:+.3f}j" if im else f"{re:.3f}" for re, im in d["poles"] if abs(re) < 1000)
        peak = f"{d['peak_time_s']:.3f}" if d["peak_time_s"] is not None else "-"
        zeta = f"{d['damping']:.3f}" if d["damping"] is not None else "-"
        wn = f"{d['natural_frequency_rad_s']:.2f}" if d["natural_frequency_rad_s"] is not None else "-"
        lines.append(f"{case:<5}{d['K']:>4}{d['A']:>5}{d['B']:>4} {d['K_c']:>7.4f} ({d['thesis_K_c']:.4f})  "
                     f"{poles:<36}{zeta:>6}{wn:>7}{d['overshoot_pct']:>7.2f}{peak:>7}{d['settling_time_s']:>8.3f}"
                     f"{d['rise_time_s']:>7.3f}")
    lines.append("")
    lines.append("Thesis (§7.2): " + "; ".join(f"case {case}: {thesis_words(case)}" for case in report["cases"]) + ".")
    lines.append("The thesis's overshoot and settling times are the second-order formulas of the dominant pair "
                 "(ignoring the lead's zero): " + "; ".join(
                     f"case {c}: {d['second_order_formulas']['overshoot_pct']:.2f}% , "
                     f"{d['second_order_formulas']['settling_time_s']:.3f} s"
                     for c, d in report["cases"].items() if d["second_order_formulas"]) + ".")
    f1 = report["cases"]["1"]["second_order_formulas"]
    lines.append(f"Rise times here are 10-90% of the step. The thesis's 'rise time 0.166 s' for case 1 is t_p minus the "
                 f"0-100% rise time: {f1['peak_time_s']:.3f} - {f1['rise_time_0_100_s']:.3f} = "
                 f"{f1['peak_time_s'] - f1['rise_time_0_100_s']:.3f} s.")
    return "\n".join(lines)


def _printed_poles(poles) -> str:
    """Poles as the thesis prints them: each conjugate pair once, by its upper half."""
    return ", ".join(f"{re:g}{im:+g}j" if im else f"{re:g}" for re, im in poles if im >= 0)


def thesis_words(case: str) -> str:
    """The thesis's printed design predictions for ``case`` (model/thesis.py), in words."""
    t = THESIS_PREDICTIONS[case]
    return "; ".join([f"K_c {t['K_c']:g}", f"poles {_printed_poles(t['poles'])}"]
                     + [f"{k} {t[k]:g}" for k in PREDICTED_FIGURES if k in t])


PREDICTED_FIGURES = ("overshoot_pct", "settling_time_s", "rise_time_s", "peak_time_s")  # those §7.2 prints


def comparison_rows(report: dict) -> list[tuple[str, str, str]]:
    """Each case beside the thesis's printed predictions: (case with its K, A, B; the thesis's
    words; the exact step's), the rows of the report's design section and the README's table."""
    rows = []
    for case, c in report["cases"].items():
        t = THESIS_PREDICTIONS[case]
        poles = ", ".join(f"{re:.3f}{im:+.3f}j" if im else f"{re:.3f}" for re, im in c["poles"]
                          if abs(re) < 1000 and im >= 0)
        twin = [f"overshoot_pct {c['overshoot_pct']:.2f}"] + [f"{k} {c[k]:.3g}" for k in PREDICTED_FIGURES[1:]
                                                              if k in t and c.get(k) is not None]
        rows.append((f"{case} ({c['K']}, {c['A']}, {c['B']})", thesis_words(case),
                     f"K_c {c['K_c']:.4f}; poles {poles}; " + "; ".join(twin)))
    return rows
