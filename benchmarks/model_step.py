"""Cost of one physics step (``mj_step`` alone) of each scene, beside a bare free-floating box on
the same options, with the tyres' spin resistance where each place puts it (issue 24: the
contact patches' scene carries four contact sensors and no friction on the steering shafts
beyond their bearings'; the shafts' scene a Coulomb friction constraint on each; the patches'
own law runs in the twin's compiled loop, outside ``mj_step``, and ``twin bench`` counts it).

Prints ratios measured in one run (machines here are noisy; compare within a run only):
    python benchmarks/model_step.py [--seconds 2]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from model.arenas import ARENAS
from model.params import DEFAULT_PARAMS, SPIN_RESISTANCE_PLACES
from model.scene import load_scene

BOX_XML = """<mujoco><option timestep="0.001024" integrator="implicitfast" solver="Newton" cone="elliptic"/>
<worldbody><geom type="plane" size="5 5 .1"/><body pos="0 0 .1"><freejoint/>
<geom type="box" size=".1 .1 .1"/></body></worldbody></mujoco>"""


def step_cost_us(model: mujoco.MjModel, data: mujoco.MjData, seconds: float, torques: bool) -> float:
    rng = np.random.default_rng(0)
    steps = int(seconds / model.opt.timestep)
    low, high = model.actuator_ctrlrange.T if model.nu else (None, None)
    start = time.perf_counter()
    for i in range(steps):
        if torques and i % 20 == 0:
            data.ctrl[:] = rng.uniform(low, high) * 0.2
        mujoco.mj_step(model, data)
    return (time.perf_counter() - start) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per measurement")
    args = parser.parse_args()
    box = mujoco.MjModel.from_xml_string(BOX_XML)
    box_us = step_cost_us(box, mujoco.MjData(box), args.seconds, torques=False)
    print(f"{'scene':<20} {'spin resistance':<16} {'us/step':>8} {'x box':>6} {'real-time factor':>17}")
    print(f"{'bare box':<20} {'':<16} {box_us:8.1f} {1.0:6.1f} {box.opt.timestep * 1e6 / box_us:17.0f}")
    for name in ARENAS:
        for place in SPIN_RESISTANCE_PLACES:
            scene = load_scene(name, "tile", DEFAULT_PARAMS.with_changes(simulation={"spin_resistance": place}))
            us = step_cost_us(scene.model, scene.make_data(), args.seconds, torques=True)
            print(f"{name:<20} {place:<16} {us:8.1f} {us / box_us:6.1f} {scene.model.opt.timestep * 1e6 / us:17.0f}")


if __name__ == "__main__":
    main()
