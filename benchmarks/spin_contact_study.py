"""Feasibility study of the tyres' spin resistance at the floor contact (issue 24, item 1).

The robot on the open floor, its chips in the loop, turns its wheels through the issue's seven
steering moves (0 -> 90, 180, 90, 0, 120, 240, 0 degrees), each run until the steering chip has
settled, on each floor, with the spin resistance where ``simulation.spin_resistance`` puts it:
on the steering shafts (the earlier model), at each tyre-floor contact as MuJoCo's
torsional friction (with MuJoCo's frictional impedance ratio and no-slip iterations varied), or
as the compiled loop's contact-patch (bristle) model at each tyre (twin/tyre_patch.py).

Per floor and variant, measured at every physics step of the moves:
- the frame's yaw change over each move (degrees; the issue's measure of gyration);
- lost contacts: steps at which a drive wheel has no contact with the floor (and, apart, the
  sprung odometry wheel);
- chatter: reversals of a drive wheel's spin about the vertical while its steering is not being
  commanded to reverse (per wheel per second of moving), and how far a wheel swings back
  against the move before it turns forward again (the median and the largest such swing, mrad):
  a stepper's step ringing through the belt reverses the spin by fractions of a milliradian, a
  tyre slipping back and forth by far more;
- the smallest normal force on a drive wheel during the moves (N; the static share is about 13 N),
  and the median rise of a drive wheel above its rest height (mm; the tyres sink 0.02-0.04 mm);
- MuJoCo warnings (the run stops at the first);
- the steering torque at the stepper on a 90-degree turn (the calibration's own measure,
  calibration/targets.py; the tile's target is 57 mNm, spec §6.3);
- the cost: wall time per physics step of the moves above (stepped from Python, one step at a
  time, so mostly Python's), and of the compiled loop alone (a 90-degree move run with
  ``run_for``, the best of three), each relative to the shafts' variant on the same floor.

With ``--discretisation`` instead, why a plain explicit contact-patch model fails where the
compiled one (twin/tyre_patch.py) does not: each tyre's patch alone on the inertia its spin turns
(the odometry castor's 6e-6 kg m^2, a drive wheel's steering assembly's 8e-5), integrated as
MuJoCo integrates an applied torque (semi-implicit Euler, the torque explicit), started spinning
at 0.5 rad/s on tile, at the static load and at three times it, for damping ratios 0.5-2: the
largest spin rate left after 2-3 s (rad/s; a stable patch leaves none) for the compiled law, for
the twist updated by Euler instead of exactly, for the damping and stiffness unbounded by the
step, and for the spin rate read one step late (``data.cvel`` after ``mj_step`` is the state
the step started from).

    python benchmarks/spin_contact_study.py [--floors smooth,tile,carpet] [--variants NAME,...] [--discretisation]

Prints Markdown tables; every number from this run.
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco
import numpy as np

from calibration.targets import measure_steering_torque
from model.arenas import get_floor
from model.params import DEFAULT_PARAMS, RobotParams
from twin.runtime import Twin, TwinConfig, TwinNumericalError
from twin.tyre_patch import patch_law

MOVES_DEG = (90.0, 180.0, 90.0, 0.0, 120.0, 240.0, 0.0)  # the seven steering moves, from 0
SETTLE_TIMEOUT_S = 6.0
TYRES = ("wheel_contact_1", "wheel_contact_2", "wheel_contact_3", "odometry_contact")
VARIANTS = {
    "shafts": {"spin_resistance": "shafts"},
    "contact": {"spin_resistance": "contact"},
    "contact-impratio10": {"spin_resistance": "contact", "contact_impratio": 10.0},
    "contact-noslip10": {"spin_resistance": "contact", "noslip_iterations": 10},
    "patch": {"spin_resistance": "patch"},
}


def variant_params(name: str) -> RobotParams:
    return DEFAULT_PARAMS.with_changes(simulation=VARIANTS[name])


class ContactWatch:
    """Per physics step: which tyres touch the floor, the drive wheels' normal forces and spin."""

    def __init__(self, twin: Twin):
        self.twin, model = twin, twin._model
        self.floor = model.geom("floor").id
        self.tyres = [model.geom(name).id for name in TYRES]
        self.wheels = [model.body(f"wheel_{k}").id for k in range(1, 4)]
        self.lost_steps = 0  # a drive wheel off the floor
        self.odometry_lost_steps = 0
        self.min_normal_n = math.inf
        self.rest_z = [float(twin._data.xpos[b][2]) for b in self.wheels]
        self.hops_m: list[float] = []  # per step, the largest rise of a drive wheel above its rest height
        self.reversals = 0
        self.moving_s = 0.0
        self._last_sign = [0, 0, 0]
        self._back = [0.0, 0.0, 0.0]  # each wheel's angle turned against the move since it reversed
        self.back_swings_rad: list[float] = []
        self.direction = 0  # the sign of the move being made
        self._force = np.zeros(6)

    def sample(self) -> None:
        model, data = self.twin._model, self.twin._data
        normal = {g: 0.0 for g in self.tyres}
        for i in range(data.ncon):
            contact = data.contact[i]
            pair = {contact.geom1, contact.geom2}
            if self.floor in pair:
                tyre = (pair - {self.floor}).pop()
                if tyre in normal:
                    mujoco.mj_contactForce(model, data, i, self._force)
                    normal[tyre] += float(self._force[0])
        if any(normal[g] <= 0.0 for g in self.tyres[:3]):
            self.lost_steps += 1
        if normal[self.tyres[3]] <= 0.0:
            self.odometry_lost_steps += 1
        self.min_normal_n = min(self.min_normal_n, *(normal[g] for g in self.tyres[:3]))
        self.hops_m.append(max(float(data.xpos[b][2]) - z for b, z in zip(self.wheels, self.rest_z)))
        for k, body in enumerate(self.wheels):
            spin = float(data.cvel[body][2])  # angular velocity about the world's vertical
            sign = 0 if abs(spin) < 1e-3 else (1 if spin > 0 else -1)
            if sign and self._last_sign[k] and sign != self._last_sign[k]:
                self.reversals += 1
            if sign:
                self._last_sign[k] = sign
            if self.direction and spin * self.direction < 0:
                self._back[k] += abs(spin) * model.opt.timestep
            elif self._back[k] > 0.0:
                self.back_swings_rad.append(self._back[k])
                self._back[k] = 0.0
        self.moving_s += model.opt.timestep


def steering_moves(params: RobotParams, floor: str) -> dict:
    """The seven moves on ``floor``: yaw per move, lost contacts, chatter, the least normal force,
    the first warning and the wall time per physics step."""
    twin = Twin(TwinConfig(arena="open", floor=floor, seed=0), params)
    twin.run_for(0.2)
    watch = ContactWatch(twin)
    yaws, warning, steps, previous = [], None, 0, 0.0
    start = time.perf_counter()
    try:
        for target in MOVES_DEG:
            watch.direction, previous = int(np.sign(target - previous)), target
            before = float(twin._truth.yaw)
            twin._steering.move_to(round(target * params.steering.counts_per_wheel_degree))
            chip, since = twin._steer_chip, None
            end = twin.time_s + SETTLE_TIMEOUT_S
            while twin.time_s < end:
                twin.step()
                steps += 1
                watch.sample()
                if abs(chip.command - chip.actual_position) <= 2:
                    since = twin.time_s if since is None else since
                    if twin.time_s - since >= 0.2:
                        break
                else:
                    since = None
            yaws.append(math.degrees(math.remainder(float(twin._truth.yaw) - before, 2 * math.pi)))
    except TwinNumericalError as error:
        warning = str(error)
    wall = time.perf_counter() - start
    swings = watch.back_swings_rad or [0.0]
    return {"median_back_swing_mrad": 1000 * float(np.median(swings)), "largest_back_swing_mrad": 1000 * max(swings),
            "yaw_deg": yaws, "lost_steps": watch.lost_steps, "odometry_lost_steps": watch.odometry_lost_steps,
            "steps": steps,
            "reversals_per_wheel_s": watch.reversals / 3 / max(watch.moving_s, 1e-9),
            "min_normal_n": watch.min_normal_n, "median_hop_mm": 1000 * float(np.median(watch.hops_m)), "warning": warning, "us_per_step": 1e6 * wall / max(steps, 1)}


def compiled_cost_us(params: RobotParams, floor: str, seconds: float = 1.5) -> float:
    """Wall time per physics step of the compiled loop alone through a 90-degree steering move
    (the best of three runs, the first compiling)."""
    best = math.inf
    for _ in range(3):
        twin = Twin(TwinConfig(arena="open", floor=floor, seed=0), params)
        twin.run_for(0.2)
        twin._steering.move_to(round(90.0 * params.steering.counts_per_wheel_degree))
        steps = round(seconds / twin._model.opt.timestep)
        start = time.perf_counter()
        twin.run_for(seconds)
        best = min(best, (time.perf_counter() - start) / steps)
    return 1e6 * best


def _plain_law(twist: float, omega: float, normal_n: float, mu: float, theta_max: float, zeta: float,
               inertia: float, dt: float, euler: bool) -> tuple[float, float]:
    """The bristle law with no bound from the step, the twist by Euler or exactly (the study's foil)."""
    k = mu * normal_n / theta_max
    if euler:
        after = twist + dt * (omega - abs(omega) * twist / theta_max)
    else:
        target = math.copysign(theta_max, omega)
        after = target + (twist - target) * math.exp(-abs(omega) * dt / theta_max) if omega else twist
    return after, -(k * after + 2 * zeta * math.sqrt(k * inertia) * (after - twist) / dt)


def bare_assembly(inertia: float, normal_n: float, mu: float, theta_max: float, zeta: float, dt: float,
                  law: str, stale: bool = False, seconds: float = 3.0) -> str:
    """The largest spin rate (rad/s) in the last second of a patch alone on ``inertia`` started at
    0.5 rad/s, ``law`` the compiled one ("compiled"), "unbounded" or "euler" (unbounded, Euler twist)."""
    omega = previous = 0.5
    twist, late = 0.0, 0.0
    steps = round(seconds / dt)
    for n in range(steps):
        read = previous if stale else omega
        if law == "compiled":
            twist, torque = patch_law(twist, read, normal_n, mu, theta_max, zeta, inertia, dt)
        else:
            twist, torque = _plain_law(twist, read, normal_n, mu, theta_max, zeta, inertia, dt, law == "euler")
        previous, omega = omega, omega + dt * torque / inertia
        if not math.isfinite(omega) or abs(omega) > 1e6:
            return f"diverges ({n} steps)"
        if n >= steps - round(1.0 / dt):
            late = max(late, abs(omega))
    return f"{late:.0e}" if late < 1e-6 else f"{late:.1f}"


def discretisation_table(params: RobotParams) -> None:
    """Print the bare-assembly table (module docstring)."""
    twin = Twin(TwinConfig(arena="open", floor="tile", seed=0), params.with_changes(simulation={"spin_resistance": "patch"}))
    twin.run_for(0.2)
    record, theta_max = twin._tyre_patches.record, params.simulation.patch_spin_compliance_rad
    print("| tyre | load | damping ratio | compiled law | compiled law, spin read a step late "
          "| unbounded by the step | unbounded, twist by Euler |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for tyre, name in ((0, "drive wheel 1"), (3, "odometry wheel")):
        inertia, mu, static = float(record["inertia_kg_m2"][tyre]), float(record["spin_coefficient_m"][tyre]), \
            float(record["normal_n"][tyre])
        for scale in (1.0, 3.0):
            for zeta in (0.5, 1.0, 2.0):
                cells = [bare_assembly(inertia, scale * static, mu, theta_max, zeta, record["timestep_s"], law, stale)
                         for law, stale in (("compiled", False), ("compiled", True), ("unbounded", False), ("euler", False))]
                print(f"| {name} (J {inertia:.1e} kg m^2) | {scale * static:.1f} N | {zeta} | " + " | ".join(cells) + " |",
                      flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--floors", default="smooth,tile,carpet")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--discretisation", action="store_true", help="print only the bare-assembly table")
    args = parser.parse_args(argv)
    if args.discretisation:
        discretisation_table(DEFAULT_PARAMS)
        return 0
    floors, variants = args.floors.split(","), args.variants.split(",")
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        parser.error(f"unknown variants {unknown}; known: {', '.join(VARIANTS)}")
    print("| floor | spin resistance | frame yaw per move (deg) | steps with a drive wheel off (odometry wheel off) "
          "| spin reversals per wheel-second | back swing, median / largest (mrad) "
          "| least drive-wheel normal force (N) | median rise of a drive wheel (mm) | steering torque (mNm) "
          "| us per step (ratio) | compiled loop, us per step (ratio) | warning |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for floor in floors:
        baseline = compiled_baseline = None
        for name in variants:
            params = variant_params(name)
            moves = steering_moves(params, floor)
            torque = measure_steering_torque(params, get_floor(floor))
            compiled = compiled_cost_us(params, floor)
            baseline = baseline or moves["us_per_step"]
            compiled_baseline = compiled_baseline or compiled
            yaws = ", ".join(f"{y:+.3f}" for y in moves["yaw_deg"])
            print(f"| {floor} | {name} | {yaws} | {moves['lost_steps']} ({moves['odometry_lost_steps']}) of {moves['steps']} | "
                  f"{moves['reversals_per_wheel_s']:.1f} | "
                  f"{moves['median_back_swing_mrad']:.3f} / {moves['largest_back_swing_mrad']:.2f} | "
                  f"{moves['min_normal_n']:.1f} | {moves['median_hop_mm']:.3f} | "
                  f"{1000 * torque:.1f} | "
                  f"{moves['us_per_step']:.0f} ({moves['us_per_step'] / baseline:.2f}) | "
                  f"{compiled:.0f} ({compiled / compiled_baseline:.2f}) | {moves['warning'] or 'none'} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
