"""A hand-written controller in the loop through dm_env: head for the goal (it is given in the
odometric frame) and slow down near it. It does not look at the sonar or the bumpers: a bump
ends the episode with a penalty (envs/tasks.py). One episode of the reach-goal task.

    python examples/dm_env_goal.py [--seed 0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from envs.dm import SynchroDriveEnv


def policy(observation: dict) -> np.ndarray:
    """Speed towards the goal, the wheels pointed at it (odometric frame, the chassis's angle taken off)."""
    x, y, theta = observation["odometry"]
    dx, dy = observation["goal_m"] - (x, y)
    speed = min(0.2, 0.8 * math.hypot(dx, dy))
    return np.array([speed, math.atan2(dy, dx) - theta, 0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = SynchroDriveEnv("reach_goal", seed=args.seed)
    step, total, steps = env.reset(), 0.0, 0
    while not step.last():
        step = env.step(policy(step.observation))
        total += step.reward
        steps += 1
    outcome = "reached the goal" if step.discount == 0.0 and step.reward > 0 else "ended"
    print(f"{outcome} after {steps} decisions ({env.twin.time_s:.1f} s simulated): return {total:.3f}")


if __name__ == "__main__":
    main()
