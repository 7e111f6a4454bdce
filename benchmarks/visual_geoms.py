"""What the robot's visual geoms cost MuJoCo (issue 26): ``twin bench``'s scene, the full model
(``load_scene()``, what rendering draws) against the model the twin steps
(``load_scene(visuals=False)``), both replaying the twin's own torques from Python, alternated;
beside them ``mj_kinematics`` and ``mj_collision`` alone.

Each figure is the least over blocks of steps (this 2-core machine is shared: the least is what
the code costs), and MuJoCo's own timer split of the step is printed for the stepped model.
Prints what it measured:
    python benchmarks/visual_geoms.py [--seconds 2] [--repeats 4]
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco
import numpy as np

from model.mjcf import VISUAL_GROUP
from model.scene import load_scene
from twin.bench import _scenario

BLOCK = 50  # steps timed together


def step_us(model: mujoco.MjModel, torques: np.ndarray) -> tuple[float, mujoco.MjData]:
    """The least cost of one ``mj_step`` over blocks of BLOCK steps replaying ``torques`` (us)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    best = float("inf")
    for i in range(0, len(torques) - BLOCK, BLOCK):
        start = time.perf_counter()
        for row in torques[i:i + BLOCK]:
            data.ctrl[:] = row
            mujoco.mj_step(model, data)
        best = min(best, (time.perf_counter() - start) / BLOCK)
    return best * 1e6, data


def call_us(model: mujoco.MjModel, data: mujoco.MjData, fn, calls: int = 100, repeats: int = 20) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn(model, data)
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


TIMERS = ("POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "POS_MAKE", "VELOCITY", "ACTUATION", "CONSTRAINT",
          "ADVANCE", "STEP")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds replayed per measurement")
    parser.add_argument("--repeats", type=int, default=4, help="alternated repeats; the least is kept")
    args = parser.parse_args()
    twin = _scenario()
    _, torques, _ = twin._run_traced(args.seconds)
    scene = twin._scene
    models = {"full (rendered)": load_scene(scene.arena, scene.floor, scene.params).model,
              "stepped (no visual geoms)": load_scene(scene.arena, scene.floor, scene.params, visuals=False).model}
    best: dict[str, dict[str, float]] = {name: {} for name in models}
    timers: dict[str, float] = {}
    for _ in range(args.repeats):
        for name, model in models.items():
            us, data = step_us(model, torques)
            figures = {"mj_step": us, "mj_kinematics": call_us(model, data, mujoco.mj_kinematics),
                       "mj_collision": call_us(model, data, mujoco.mj_collision)}
            for key, value in figures.items():
                best[name][key] = min(best[name].get(key, float("inf")), value)
            if name.startswith("stepped"):
                for timer in TIMERS:
                    stat = data.timer[int(getattr(mujoco.mjtTimer, f"mjTIMER_{timer}"))]
                    timers[timer] = min(timers.get(timer, float("inf")), stat.duration / max(1, stat.number) * 1e6)
    print(f"{len(torques)} steps replayed, least of blocks of {BLOCK} over {args.repeats} alternated repeats; "
          f"load averages {', '.join(f'{v:.1f}' for v in os.getloadavg())}")
    print(f"{'model':<28} {'geoms':>5} {'visual':>6} {'mj_step us':>10} {'mj_kinematics us':>16} {'mj_collision us':>15}")
    for name, model in models.items():
        b = best[name]
        print(f"{name:<28} {model.ngeom:5d} {int((model.geom_group == VISUAL_GROUP).sum()):6d} {b['mj_step']:10.2f} "
              f"{b['mj_kinematics']:16.2f} {b['mj_collision']:15.2f}")
    full, stepped = (best[name]["mj_step"] for name in models)
    print(f"the stepped model's mj_step: {stepped / full:.3f} of the full one's")
    print("MuJoCo's timers, stepped model (us a step, least mean of the repeats; wall clock, so load shows): "
          + ", ".join(f"{timer.lower()} {timers[timer]:.1f}" for timer in TIMERS))


if __name__ == "__main__":
    main()
