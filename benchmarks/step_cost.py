"""Where a physics step goes on the model the twin steps (issue 26): MuJoCo's own timers, phase
by phase, in the Chapter 8 arena; what the bit-identical savings of the model save; and what the
solver options that move the numbers would save.

Every Chapter 8 run spends most of its time in ``mj_step`` (about 60% of a run: the compiled
loop, twin/inner_loop.py, is mostly MuJoCo), so this is where the run time of ``twin reproduce
--full`` goes. The scenario is the twin itself (chips, motors, the tyres' contact patches) in
``rectangle-circle`` on tile, from its start pose: at rest (1 s), steering on the spot (the wheels
to 90 degrees), driving (a 0.5 m trapezoidal move) and driving while steering (the wheels to 60
degrees). Printed, per phase:

* MuJoCo's timers (``data.timer``: ``mj_step`` and its stages, us a step, their means over the
  phase, each the least over ``--repeats`` runs: wall clock on a shared machine, where the least
  is what the code costs; the load averages are printed). Position is
  kinematics (with the tendons), inertia, collision (broadphase, narrowphase), constraint assembly
  and projection; "other" is what the forward pass spends outside the timed stages (sensors,
  acceleration);
* contacts, constraint rows and the Newton solver's iterations a step (mean, most), from a second,
  identical twin stepped one step at a time (the timers come from whole phases, as in a run).

``--savings``: the stepped model as built against the variants that undo the model's
bit-identical savings (every arena surface meeting every collision geom; MuJoCo's constraint
islands on), each the least of ``--repeats`` alternated runs of the whole scenario, with whether
its ``qpos`` and ``qvel`` stay equal to the last bit at the end of every phase.

``--options``: solver options that change the numbers slightly (tolerance, iterations, line
search, solver, cone, Jacobian; no-slip iterations are 0 in the model), the same way, with the
chassis's largest departure at the phases' ends. ``--leads``: what the solver's work comes from,
model values that are not solver options (the frictional impedance, the steering shafts'
friction), the same way. ``--figures VARIANT`` (repeatable): the figures of
benchmarks/timestep_study.py (the Chapter 7 drive figures, the drive-square odometry and the
resync run, ``--quick``) at the model's 1.024 ms step with the variant against without it,
judged by that study's stated tolerance (5% of a figure, or its unit's floor), listing those
outside. An option is applied where the scenes get their options
(:func:`model.scene.set_options`), a lead through its parameter.

    python benchmarks/step_cost.py [--savings] [--options] [--leads] [--figures VARIANT]... [--repeats 20]
"""

from __future__ import annotations

import argparse
import math
import os
from typing import Callable

import mujoco
import numpy as np

import model.scene as scene_module
from controllers.hctl1100 import ChipError
from model.mjcf import BUMPER_CONTACT, HULL_CONTACT, TYRE_CONTACT
from model.scene import STEERING_SHAFTS, load_scene
from timestep_study import EXPERIMENTS, compare_figures, run  # the sibling script (benchmarks/)
from twin.api import wheel_counts
from twin.runtime import Twin, TwinConfig, TwinNumericalError

ARENA, FLOOR = "rectangle-circle", "tile"
TIMESTEP_S = 0.001024
T = mujoco.mjtTimer
TIMERS = ("STEP", "POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "COL_BROAD", "COL_NARROW", "POS_MAKE",
          "POS_PROJECT", "VELOCITY", "ACTUATION", "CONSTRAINT", "ADVANCE")
STAGES = ("POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "POS_MAKE", "POS_PROJECT", "VELOCITY", "ACTUATION",
          "CONSTRAINT", "ADVANCE", "other")
Phase = tuple[str, Callable[[Twin], None], float]
PHASES: tuple[Phase, ...] = (
    ("rest", lambda twin: None, 1.0),
    ("steering", lambda twin: twin._steering.move_to(wheel_counts(twin, 90.0)), 1.0),
    ("driving", lambda twin: twin._drive.trapezoidal_move(round(0.5 * twin.params.odometry.counts_per_m), 4, 5), 1.0),
    ("driving+steering", lambda twin: twin._steering.move_to(wheel_counts(twin, 60.0)), 0.6),
)


def every_pair(model: mujoco.MjModel) -> None:
    """The model as if every arena surface met every collision geom (before the contact bits)."""
    world = model.geom_bodyid == 0
    model.geom_conaffinity[world] = TYRE_CONTACT | BUMPER_CONTACT | HULL_CONTACT
    model.body_conaffinity[0] = TYRE_CONTACT | BUMPER_CONTACT | HULL_CONTACT


def islands_on(model: mujoco.MjModel) -> None:
    model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_ISLAND)


SAVINGS: dict[str, Callable[[mujoco.MjModel], None] | None] = {
    "as built": None, "every arena surface meets every geom": every_pair, "constraint islands on": islands_on}


def _set(field: str, value) -> Callable[[mujoco.MjOption], None]:
    def apply(opt) -> None:
        setattr(opt, field, value)
    return apply


OPTIONS: dict[str, Callable | None] = {
    "as built": None,
    "tolerance=1e-7": _set("tolerance", 1e-7),
    "tolerance=1e-6": _set("tolerance", 1e-6),
    "tolerance=1e-5": _set("tolerance", 1e-5),
    "iterations=4": _set("iterations", 4),
    "iterations=2": _set("iterations", 2),
    "ls_iterations=5": _set("ls_iterations", 5),
    "ls_tolerance=0.1": _set("ls_tolerance", 0.1),
    "solver=CG": _set("solver", mujoco.mjtSolver.mjSOL_CG),
    "solver=PGS": _set("solver", mujoco.mjtSolver.mjSOL_PGS),
    "cone=pyramidal": _set("cone", mujoco.mjtCone.mjCONE_PYRAMIDAL),
    "jacobian=sparse": _set("jacobian", mujoco.mjtJacobian.mjJAC_SPARSE),
}


def _model_value(field: str, value) -> Callable[[mujoco.MjModel], None]:
    def apply(model: mujoco.MjModel) -> None:
        for joint in STEERING_SHAFTS:
            getattr(model, field)[model.joint(joint).dofadr[0]] = value
    return apply


def _impratio(value: float) -> Callable[[mujoco.MjModel], None]:
    def apply(model: mujoco.MjModel) -> None:
        model.opt.impratio = value
    return apply


# What the solver's work comes from, for the record (they change the model, not only the solver):
# name -> (the change to the compiled model, the parameter change for --figures where there is one).
LEADS: dict[str, tuple[Callable[[mujoco.MjModel], None], tuple[str, ...] | None]] = {
    "contact_impratio=10": (_impratio(10.0), ("simulation.contact_impratio=10",)),
    "contact_impratio=1": (_impratio(1.0), ("simulation.contact_impratio=1",)),
    "steering shafts' friction at MuJoCo's default solref (0.02 s)": (_model_value("dof_solref", [0.02, 1.0]), None),
    "no steering shaft friction": (_model_value("dof_frictionloss", 0.0), None),
}


def _on_model(option: Callable | None) -> Callable[[mujoco.MjModel], None] | None:
    """An option's change (to ``MjOption``) as a change to a compiled model."""
    if option is None:
        return None

    def apply(model: mujoco.MjModel) -> None:
        option(model.opt)
    return apply


def _twin(change: Callable[[mujoco.MjModel], None] | None = None) -> Twin:
    scene = load_scene(ARENA, FLOOR, visuals=False)
    if change is not None:
        change(scene.model)
    return Twin(TwinConfig(arena=ARENA, floor=FLOOR), scene=scene)


def _reset_timers(data: mujoco.MjData) -> None:
    for t in range(int(T.mjNTIMER)):
        data.timer[t].duration, data.timer[t].number = 0.0, 0


def _timers_us(data: mujoco.MjData) -> dict[str, float]:
    def mean(name: str) -> float:
        stat = data.timer[int(getattr(T, f"mjTIMER_{name}"))]
        return stat.duration / max(1, stat.number) * 1e6
    out = {name: mean(name) for name in TIMERS}
    out["other"] = mean("FORWARD") - sum(mean(n) for n in ("POSITION", "VELOCITY", "ACTUATION", "CONSTRAINT"))
    return out


def run_phases(change: Callable[[mujoco.MjModel], None] | None = None) -> tuple[dict[str, dict[str, float]], list[np.ndarray]]:
    """The scenario on a twin whose model ``change`` alters: each phase's timers (one run each,
    as in a run) and the state (qpos, qvel) at its end."""
    twin = _twin(change)
    data, timers, states = twin._data, {}, []
    for name, start, seconds in PHASES:
        start(twin)
        _reset_timers(data)
        twin.run_for(seconds)
        timers[name] = _timers_us(data)
        states.append(np.concatenate([data.qpos, data.qvel]))
    return timers, states


def phase_counts() -> dict[str, dict[str, float]]:
    """Contacts, constraint rows and Newton iterations a step, each phase, stepping one at a time."""
    twin = _twin()
    data, h, out = twin._data, twin._model.opt.timestep, {}
    for name, start, seconds in PHASES:
        start(twin)
        rows = []
        for _ in range(round(seconds / h)):
            twin.run_for(h)
            rows.append((data.ncon, data.nefc, int(data.solver_niter[0])))
        a = np.array(rows, dtype=float)
        out[name] = {"ncon": a[:, 0].mean(), "nefc": a[:, 1].mean(), "niter": a[:, 2].mean(), "niter_max": a[:, 2].max()}
    return out


def load() -> str:
    return ", ".join(f"{v:.1f}" for v in os.getloadavg())


def print_phases(repeats: int) -> None:
    timers: dict[str, dict[str, float]] = {}
    for _ in range(repeats):
        for phase, figures in run_phases()[0].items():
            timers[phase] = {k: min(v, timers.get(phase, {}).get(k, math.inf)) for k, v in figures.items()}
    counts = phase_counts()
    print(f"MuJoCo's timers on {ARENA} / {FLOOR}, us a step (each the least over {repeats} runs of its phase's mean; "
          f"load averages {load()})\n")
    print("| stage | " + " | ".join(name for name, _, _ in PHASES) + " |")
    print("| --- |" + " --- |" * len(PHASES))
    labels = {"STEP": "mj_step", "POS_KINEMATICS": "kinematics (and tendons)", "POS_INERTIA": "inertia",
              "POS_COLLISION": "collision", "COL_BROAD": "- broadphase", "COL_NARROW": "- narrowphase",
              "POS_MAKE": "constraint assembly", "POS_PROJECT": "constraint projection", "VELOCITY": "velocity",
              "ACTUATION": "actuation", "CONSTRAINT": "constraint solver", "ADVANCE": "integration",
              "other": "other (sensors, acceleration)"}
    for key, label in labels.items():
        if key == "ADVANCE":
            print("| sum of the stages above | " + " | ".join(
                f"{sum(timers[name][k] for k in STAGES):.2f}" for name, _, _ in PHASES) + " |")
        print(f"| {label} | " + " | ".join(f"{timers[name][key]:.2f}" for name, _, _ in PHASES) + " |")
    for key, label in (("ncon", "contacts"), ("nefc", "constraint rows"), ("niter", "Newton iterations (mean)"),
                       ("niter_max", "Newton iterations (most)")):
        print(f"| {label} | " + " | ".join(f"{counts[name][key]:.3g}" for name, _, _ in PHASES) + " |")


COLUMNS = (("STEP", "mj_step"), ("POS_COLLISION", "collision"), ("POS_MAKE", "constraint assembly"),
           ("CONSTRAINT", "constraint solver"))


def compare(variants: dict[str, Callable | None], repeats: int, what: str) -> None:
    """Each variant's mj_step and the stages that differ (us a step over the whole scenario, the
    least over alternated repeats), and how its state at the phases' ends compares with the first
    variant's; a variant the twin cannot run says why. On a loaded machine compare the stages a
    variant changes: the whole step's mean over thousands of steps takes up the load."""
    steps = {p: s for p, _, s in PHASES}
    best: dict[str, dict[str, float]] = {name: {} for name in variants}
    states: dict[str, list[np.ndarray]] = {}
    failed: dict[str, str] = {}
    for _ in range(repeats):
        for name, change in variants.items():
            if name in failed:
                continue
            try:
                timers, ends = run_phases(change)
            except (ChipError, TwinNumericalError) as error:
                failed[name] = f"{type(error).__name__}: {error}"
                continue
            for key, _ in COLUMNS:
                us = sum(timers[p][key] * steps[p] for p in steps) / sum(steps.values())
                best[name][key] = min(best[name].get(key, math.inf), us)
            states[name] = ends
    first = next(iter(variants))
    reference, base = states[first], best[first]["STEP"]
    print(f"\n{what}: us a step over the whole scenario (least of {repeats} alternated runs; load averages {load()})\n")
    print("| variant | " + " | ".join(label for _, label in COLUMNS) + " | of as built | state at the phases' ends |")
    print("| --- |" + " --- |" * (len(COLUMNS) + 2))
    for name in variants:
        if name in failed:
            print(f"| {name} |" + " |" * (len(COLUMNS) + 1) + f" the twin stops: {failed[name]} |")
            continue
        same = all(np.array_equal(a.view(np.uint64), b.view(np.uint64)) for a, b in zip(states[name], reference))
        moved = max(float(np.abs(a[:3] - b[:3]).max()) for a, b in zip(states[name], reference))
        verdict = "identical to the last bit" if same else f"differs: the chassis by up to {moved * 1e3:.3g} mm"
        print(f"| {name} | " + " | ".join(f"{best[name][key]:.2f}" for key, _ in COLUMNS)
              + f" | {best[name]['STEP'] / base:.3f} | {verdict} |")


def figures(names: list[str]) -> None:
    """The timestep study's figures (``--quick``) at 1.024 ms with each variant against the model as
    built, judged by that study's tolerance; the figures that moved are listed."""
    plain = {name: run(name, TIMESTEP_S, True) for name in EXPERIMENTS}
    original = scene_module.set_options
    for variant in names:
        if variant in OPTIONS:
            apply, sets = OPTIONS[variant], ()
        else:
            apply, sets = None, LEADS[variant][1]

        def with_option(spec: mujoco.MjSpec, params) -> None:
            original(spec, params)
            apply(spec.option)

        rows, verdicts = [], []
        for name in EXPERIMENTS:
            scene_module.set_options = with_option if apply is not None else original
            try:
                changed, changed_wall, changed_failed = run(name, TIMESTEP_S, True, sets)
            finally:
                scene_module.set_options = original
            before, before_wall, before_failed = plain[name]
            rows.append(f"| **{name}** | wall {before_wall:.1f} s | wall {changed_wall:.1f} s | | |")
            if before_failed or changed_failed:
                verdicts.append(False)
                rows.append(f"| {name} | {before_failed or ''} | {changed_failed or ''} | | **failed** |")
            rows += compare_figures(before, changed, verdicts, only_outside=True)
        print(f"\nThe timestep study's figures (--quick) at 1.024 ms, {variant} against as built "
              "(the figures outside the tolerance):\n")
        print(f"| figure | as built | {variant} | change | tolerance |")
        print("| --- | --- | --- | --- | --- |")
        print("\n".join(rows))
        print(f"\n{sum(verdicts)} of {len(verdicts)} figures within the tolerance.")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--savings", action="store_true", help="the bit-identical savings against their undoing")
    parser.add_argument("--options", action="store_true", help="the solver options that change the numbers")
    parser.add_argument("--leads", action="store_true", help="what the solver's work comes from (model changes)")
    figure_variants = [name for name in OPTIONS if name != "as built"] + [n for n, (_, sets) in LEADS.items() if sets]
    parser.add_argument("--figures", action="append", default=[], choices=figure_variants, metavar="VARIANT",
                        help=f"the timestep study's figures with this variant against without (repeatable): "
                             f"{', '.join(figure_variants)}")
    parser.add_argument("--repeats", type=int, default=20, help="alternated runs of the scenario; the least is kept")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    print_phases(args.repeats)
    if args.savings:
        compare(SAVINGS, args.repeats, "The model's bit-identical savings undone")
    if args.options:
        compare({name: _on_model(fn) for name, fn in OPTIONS.items()}, args.repeats, "Solver options")
    if args.leads:
        compare({"as built": None, **{name: change for name, (change, _) in LEADS.items()}}, args.repeats,
                "What the solver's work comes from (these change the model)")
    if args.figures:
        figures(args.figures)


if __name__ == "__main__":
    main()
